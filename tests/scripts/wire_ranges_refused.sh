#!/usr/bin/env bash
# Parameters and options that travel on the wire are refused beyond what the wire carries
# (the limits come from the frame catalogue, can/codec/catalogue.hpp), instead of being
# accepted and silently clamped by the encoder: exit 2, one line naming the value.
#   OperatorCommand wn_rad_s <= 0.0065535, zeta <= 10.23; SimStep dt_s <= 1048.575 s (the
#   lockstep step = controller.period_s); SensorTime sim_time_s <= 68719476.735 s (--duration-s).
# Usage: wire_ranges_refused.sh TETHER_FW TETHER_PLANT WORK
set -uo pipefail
FW=$1 PLANT=$2 WORK=$3
rm -rf "$WORK"; mkdir -p "$WORK"
export TETHER_BUS_DIR=$WORK/bus
fail=0
refused() {   # refused WHAT PROGRAM ARGS...: exit 2 and one line on stderr naming WHAT
  local what=$1; shift
  local err rc
  err=$(timeout 10 "$@" 2>&1 >/dev/null); rc=$?
  if ((rc == 2)) && [[ $(wc -l <<<"$err") == 1 && $err == *"$what"* ]]; then
    echo "ok: refused: ${*:2}"
  else
    echo "FAIL: ${*:2}: rc=$rc, stderr: $err"; fail=1
  fi
}
refused "wn_rad_s" "$FW" --bus unix:w --wn 0.05 --duration-s 1
refused "wn_rad_s" "$FW" --bus unix:w --set controller.wn_rad_s=0.0066 --duration-s 1
refused "zeta" "$FW" --bus unix:w --zeta 15 --duration-s 1
refused "controller.period_s" "$FW" --bus unix:w --set controller.period_s=2000 --duration-s 1
refused "duration" "$FW" --bus unix:w --duration-s 1e8
refused "duration" "$PLANT" --bus unix:w --duration-s 1e8
refused "zeta" "$PLANT" --bus unix:w --set controller.zeta=12 --duration-s 1
exit $fail
