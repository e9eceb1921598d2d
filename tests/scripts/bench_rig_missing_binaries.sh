#!/usr/bin/env bash
# scripts/bench-rig.sh without its build (a missing folder, or binaries not built there) stops
# with exit 1 and ONE line naming what is missing, before it runs anything.
#   bench_rig_missing_binaries.sh REPO_ROOT WORK_DIR
set -euo pipefail
root=$1 work=$2
rm -rf "$work"; mkdir -p "$work/empty" "$work/partial/plant" "$work/partial/firmware"
expect() {  # $1 = case, $2 = regex of the one stderr line, $3.. = bench-rig arguments
  local name=$1 want=$2 rc=0
  shift 2
  "$root/scripts/bench-rig.sh" "$@" >"$work/$name.out" 2>"$work/$name.err" || rc=$?
  [[ $rc == 1 ]] || { echo "FAIL $name: exit $rc, expected 1"; cat "$work/$name.err"; exit 1; }
  [[ $(wc -l <"$work/$name.err") == 1 ]] || { echo "FAIL $name: not one line:"; cat "$work/$name.err"; exit 1; }
  grep -Eq "$want" "$work/$name.err" || { echo "FAIL $name: '$(cat "$work/$name.err")' does not match '$want'"; exit 1; }
  [[ ! -s $work/$name.out ]] || { echo "FAIL $name: printed a result"; cat "$work/$name.out"; exit 1; }
  echo "ok $name: $(cat "$work/$name.err")"
}
expect no-folder '^bench-rig: error: --build-dir .*/nowhere: not a folder' --build-dir "$work/nowhere"
expect nothing-built '^bench-rig: error: not built in .*/empty: tether-plant tether-fw rig_bus_pingpong ' --build-dir "$work/empty"
printf '#!/bin/sh\nexit 9\n' >"$work/partial/plant/tether-plant"
printf '#!/bin/sh\nexit 9\n' >"$work/partial/firmware/tether-fw"
chmod +x "$work/partial/plant/tether-plant" "$work/partial/firmware/tether-fw"
expect no-pingpong '^bench-rig: error: not built in .*/partial: rig_bus_pingpong rig_slice_exec rig_stall_detector \(' --build-dir "$work/partial"
