#!/usr/bin/env bash
# scripts/bench-rig.sh stopped in the middle of a block (SIGTERM) leaves none of the processes it
# started running: the blocks run in $(...) / <(...) subshells, and the PIDs they start must
# still reach the script's EXIT trap. Fake binaries that sleep stand in for the rig.
#   bench_rig_stops_its_processes.sh REPO_ROOT WORK_DIR
set -euo pipefail
root=$1 work=$2
command -v cyclictest >/dev/null || { echo "SKIP: no cyclictest"; exit 0; }
rm -rf "$work"; mkdir -p "$work/build/plant" "$work/build/firmware" "$work/build/bench"
started=$work/started
for b in plant/tether-plant firmware/tether-fw; do
  printf '#!/bin/sh\necho $$ >>%s\nexec sleep 60\n' "$started" >"$work/build/$b"
done
printf '%s\n' '#!/bin/sh' "echo '{\"round_trips_per_s\": 1000}'" >"$work/build/bench/rig_bus_pingpong"
printf '%s\n' '#!/bin/sh' 'shift' 'exec "$@"' >"$work/build/bench/rig_slice_exec"
printf '%s\n' '#!/bin/sh' "echo '{\"late\": 0, \"max_us\": 0, \"late_first\": []}'" >"$work/build/bench/rig_stall_detector"
chmod +x "$work/build/plant/tether-plant" "$work/build/firmware/tether-fw" "$work/build/bench/rig_bus_pingpong" \
  "$work/build/bench/rig_slice_exec" "$work/build/bench/rig_stall_detector"
"$root/scripts/bench-rig.sh" --build-dir "$work/build" >"$work/out" 2>"$work/err" &
bench=$!
for _ in $(seq 100); do  # the first lockstep block: the fake plant and fw both sleeping
  [[ -f $started && $(wc -l <"$started") -ge 2 ]] && break
  sleep 0.1
done
[[ -f $started && $(wc -l <"$started") -ge 2 ]] || { echo "FAIL: the fake plant and fw did not start"; cat "$work/err"; kill -TERM "$bench" 2>/dev/null || true; exit 1; }
kill -TERM "$bench"
wait "$bench" || true
sleep 0.5
left=""
# Alive: present and not a zombie (a killed orphan waits for init to reap it).
alive() { [[ -r /proc/$1/stat ]] && [[ $(awk '{print $3}' "/proc/$1/stat" 2>/dev/null) != Z ]]; }
while read -r p; do alive "$p" && left+=" $p"; done <"$started"
if [[ -n $left ]]; then
  echo "FAIL: still running after bench-rig stopped:$left"
  for p in $left; do kill -TERM "$p" 2>/dev/null || true; done
  exit 1
fi
echo "ok: the $(wc -l <"$started") processes bench-rig had started are stopped with it"
