#!/usr/bin/env bash
# Babbling node: floods a high-priority identifier (default 0x000, which wins every arbitration).
#   vcan:     cangen IF -I ID -L 8 -g GAP_MS (can-utils)
#   unix bus: tether-canutil flood (receivers' queues fill; their senders count peer drops)
#   scripts/fault-flood.sh --bus unix:ctl [--id 000] [--rate-hz 0 (max)] [--duration-s 5] [--sim-sync-s 1]
# tether-canutil flood (unix bus; vcan without cangen) prints, when its first frame is on the bus,
# "first frame sent at sim_t=T s" (the newest valid SensorTime it has received; sim_t=unknown if
# none), and its summary ends in "first frame at sim_t=T s"; both pass through unchanged. It
# waits up to --sim-sync-s S (wall seconds, default 1) for a first SensorTime before acting.
# Its JSON line (scripts/lib/fault-common.sh) carries that time as sim_time_s (null with cangen).
# Undo: the flooder is stopped (end of --duration-s or Ctrl-C).
set -euo pipefail
source "$(dirname "$0")/lib/fault-common.sh"
bus="" id=000 rate=0 dur=0 sync=1
while (($#)); do
  fault_need_value "$@"
  case $1 in
    --bus) bus=$2; shift 2 ;;
    --id) id=$2; shift 2 ;;
    --rate-hz) rate=$2; shift 2 ;;
    --duration-s) dur=$2; shift 2 ;;
    --sim-sync-s) sync=$2; shift 2 ;;
    -h|--help) sed -n '2,10p' "$0"; exit 0 ;;
    *) fault_usage_die "unknown argument '$1'" ;;
  esac
done
[[ -n $bus ]] || fault_usage_die "--bus SPEC is required"
fault_is_hexid "$id" || fault_usage_die "--id must be hex"
fault_is_number "$rate" && fault_is_number "$dur" || fault_usage_die "--rate-hz/--duration-s must be numbers"
fault_is_number "$sync" || fault_usage_die "--sim-sync-s must be a number"
if fault_is_socketcan "$bus" && command -v cangen >/dev/null; then
  gap=0; [[ $rate != 0 ]] && gap=$(awk -v r="$rate" 'BEGIN{printf "%.3f", 1000/r}')
  cangen "$bus" -I "$(printf '%03X' $((16#${id#0x})))" -L 8 -D i -g "$gap" -i &
  pid=$!
  fault_on_undo "kill -INT $pid 2>/dev/null; wait $pid 2>/dev/null || true"
  fault_say "flooding id $id on $bus (pid $pid, rate ${rate/#0/max} Hz)"
  fault_report flood "" "$id" null
else
  # the flooder's output goes through fault_relay_injector (its JSON line); the relay ends
  # when the flooder does, and the undo waits for both
  pidf=$(mktemp /tmp/fault-flood.XXXXXX.pid)
  { "$(fault_bin tether-canutil)" flood "$bus" --id "${id#0x}" --rate-hz "$rate" --sim-sync-s "$sync" &
    echo "$!" >"$pidf"; wait "$!"; } | fault_relay_injector flood "$id" &
  relay=$!
  for _ in $(seq 200); do [[ -s $pidf ]] && break; sleep 0.01; done
  pid=$(<"$pidf"); rm -f "$pidf"
  [[ -n $pid ]] || fault_die "the flooder did not start" 1
  fault_on_undo "kill -INT $pid 2>/dev/null; wait $relay 2>/dev/null || true"
  fault_say "flooding id $id on $bus (pid $pid, rate ${rate/#0/max} Hz)"
fi
fault_hold "$dur"
