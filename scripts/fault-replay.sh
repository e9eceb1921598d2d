#!/usr/bin/env bash
# Replays old frames: records the bus for --record-s seconds (or takes --log FILE, a candump -l
# log), waits --wait-s, then sends the recorded frames again (old counters, old sample times).
#   vcan:     candump -l to record, canplayer to replay
#   unix bus: tether-canutil dump --log / tether-canutil replay
#   scripts/fault-replay.sh --bus unix:ctl [--id 110] [--record-s 2 | --log FILE] [--wait-s 1] [--gap-ms 1] [--sim-sync-s 1]
# tether-canutil replay (unix bus; vcan without canplayer) prints, when its first frame is on the bus,
# "first frame sent at sim_t=T s" (the newest valid SensorTime it has received; sim_t=unknown if
# none), and its summary ends in "first frame at sim_t=T s"; both pass through unchanged. It
# waits up to --sim-sync-s S (wall seconds, default 1) for a first SensorTime before acting.
# Its JSON line (scripts/lib/fault-common.sh) carries that time as sim_time_s (null with canplayer).
# Nothing to undo: the replayed frames are gone once sent (Ctrl-C stops the replay).
set -euo pipefail
source "$(dirname "$0")/lib/fault-common.sh"
bus="" id="" rec=2 log="" wait_s=1 gap=1 sync=1
while (($#)); do
  fault_need_value "$@"
  case $1 in
    --bus) bus=$2; shift 2 ;;
    --id) id=$2; shift 2 ;;
    --record-s) rec=$2; shift 2 ;;
    --log) log=$2; shift 2 ;;
    --wait-s) wait_s=$2; shift 2 ;;
    --gap-ms) gap=$2; shift 2 ;;
    --sim-sync-s) sync=$2; shift 2 ;;
    -h|--help) sed -n '2,11p' "$0"; exit 0 ;;
    *) fault_usage_die "unknown argument '$1'" ;;
  esac
done
[[ -n $bus ]] || fault_usage_die "--bus SPEC is required"
[[ -z $id ]] || fault_is_hexid "$id" || fault_usage_die "--id must be a hex identifier"
fault_is_number "$rec" && fault_is_number "$wait_s" || fault_usage_die "--record-s/--wait-s must be numbers"
fault_is_number "$sync" || fault_usage_die "--sim-sync-s must be a number"
cu=$(fault_bin tether-canutil)
if [[ -z $log ]]; then
  log=$(mktemp /tmp/fault-replay.XXXXXX.log)
  fault_on_undo "rm -f '$log'"
  idopt=(); [[ -n $id ]] && idopt=(--id "${id#0x}")
  "$cu" dump "$bus" --quiet --duration-s "$rec" --log "$log" "${idopt[@]}" >/dev/null
  fault_say "recorded $(wc -l <"$log") frames of $bus${id:+ (id $id)} in $rec s"
fi
[[ -s $log ]] || fault_die "nothing recorded/readable in $log" 1
sleep "$wait_s"
if fault_is_socketcan "$bus" && command -v canplayer >/dev/null; then
  chan=$(awk 'NR==1{print $2}' "$log")
  filt=$log
  if [[ -n $id ]]; then filt=$(mktemp); fault_on_undo "rm -f '$filt'"; grep -i " $(printf '%03X' $((16#${id#0x})))#" "$log" >"$filt" || true; fi
  canplayer -I "$filt" -g "${gap%.*}" "$bus=$chan"
  fault_say "replayed $(wc -l <"$filt") old frames on $bus with canplayer"
  fault_report replay "" "$bus" null
else
  idopt=(); [[ -n $id ]] && idopt=(--id "${id#0x}")
  "$cu" replay "$bus" "$log" --gap-ms "$gap" --sim-sync-s "$sync" "${idopt[@]}" | fault_relay_injector replay "$bus"
  fault_say "replayed old frames on $bus"
fi
