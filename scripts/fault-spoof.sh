#!/usr/bin/env bash
# Spurious frames: captures the next frames of an E2E-protected id on the bus and sends forged
# copies, with a wrong alive counter (receiver: WRONG_SEQUENCE, or REPEATED with delta 0) or a
# CRC over another data ID (receiver: WRONG_CRC). Works on vcan and the unix bus.
#   scripts/fault-spoof.sh --bus unix:ctl --id 110 [--counter-delta 8] [--data-id E111] [--count 5] [--sim-sync-s 1]
# tether-canutil spoof prints, when its first frame is on the bus,
# "first frame sent at sim_t=T s" (the newest valid SensorTime it has received; sim_t=unknown if
# none), and its summary ends in "first frame at sim_t=T s"; both pass through unchanged. It
# waits up to --sim-sync-s S (wall seconds, default 1) for a first SensorTime before acting.
# Its JSON line (scripts/lib/fault-common.sh) carries that time as sim_time_s.
# Nothing to undo once sent.
set -euo pipefail
source "$(dirname "$0")/lib/fault-common.sh"
bus="" id="" delta=8 did="" count=5 sync=1
while (($#)); do
  fault_need_value "$@"
  case $1 in
    --bus) bus=$2; shift 2 ;;
    --id) id=$2; shift 2 ;;
    --counter-delta) delta=$2; shift 2 ;;
    --data-id) did=$2; shift 2 ;;
    --count) count=$2; shift 2 ;;
    --sim-sync-s) sync=$2; shift 2 ;;
    -h|--help) sed -n '2,10p' "$0"; exit 0 ;;
    *) fault_usage_die "unknown argument '$1'" ;;
  esac
done
[[ -n $bus ]] || fault_usage_die "--bus SPEC is required"
fault_is_hexid "$id" || fault_usage_die "--id ID (hex) is required"
fault_is_number "$sync" || fault_usage_die "--sim-sync-s must be a number"
args=(spoof "$bus" --id "${id#0x}" --counter-delta "$delta" --count "$count" --sim-sync-s "$sync")
[[ -n $did ]] && args+=(--data-id "${did#0x}")
"$(fault_bin tether-canutil)" "${args[@]}" | fault_relay_injector spoof "$id" ||
  fault_die "spoofing failed (is traffic of id $id on $bus?)" 1
