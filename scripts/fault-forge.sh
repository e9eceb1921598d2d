#!/usr/bin/env bash
# Forged frames as an attacker on the bus sends them (no key): follows each of the next --count
# genuine frames of an E2E-protected id at once with a forged copy, its alive counter moved by
# --counter-delta (1: the counter+1 takeover, the genuine next frame then looks like a repeat)
# and its payload replaced: --setpoint-ohm V or --open-circuit for ResistorSetpoint (100),
# --sim-time-s T for SensorTime (112: the next sample's time); CRC over the frame's own data ID
# (CRC-valid). Each forgery follows the newest genuine frame seen (tether-canutil spoof --follow).
#   scripts/fault-forge.sh --bus unix:ctl --id 100 --setpoint-ohm 0 [--counter-delta 1] [--count 300]
#   scripts/fault-forge.sh --bus unix:ctl --id 112 --sim-time-s 6e7 [--count 1]
#   [--trigger TID] [--timeout-s 20] [--sim-sync-s 1]
# --trigger TID: send each forgery when a frame of TID passes (e.g. 120, the SimStep that makes
# the next sample: the forged SensorTime is then on the bus ahead of the genuine one).
# --burst N: N forgeries per genuine frame, counters + 0..N-1 beyond --counter-delta (and the
# samples 1..N ahead): one still fits when the forger lags the stream.
# tether-canutil spoof does it and prints "first frame sent at sim_t=T s" and its JSON line;
# this script's JSON line (scripts/lib/fault-common.sh) carries that time as sim_time_s.
# Nothing to undo once sent.
set -euo pipefail
source "$(dirname "$0")/lib/fault-common.sh"
bus="" id="" delta=1 count=1 sync=1 timeout=20 payload=() trigger=()
while (($#)); do
  case $1 in
    --open-circuit) payload=(--open-circuit); shift; continue ;;
    -h|--help) sed -n '2,12p' "$0"; exit 0 ;;
  esac
  fault_need_value "$@"
  case $1 in
    --bus) bus=$2; shift 2 ;;
    --id) id=$2; shift 2 ;;
    --counter-delta) delta=$2; shift 2 ;;
    --count) count=$2; shift 2 ;;
    --setpoint-ohm|--sim-time-s) payload=("$1" "$2"); shift 2 ;;
    --timeout-s) timeout=$2; shift 2 ;;
    --sim-sync-s) sync=$2; shift 2 ;;
    --trigger) trigger=(--trigger "$2"); shift 2 ;;
    --burst) trigger+=(--burst "$2"); shift 2 ;;
    *) fault_usage_die "unknown argument '$1'" ;;
  esac
done
[[ -n $bus ]] || fault_usage_die "--bus SPEC is required"
fault_is_hexid "$id" || fault_usage_die "--id ID (hex) is required"
((${#payload[@]})) || fault_usage_die "a payload is required: --setpoint-ohm V, --open-circuit or --sim-time-s T"
fault_is_number "$sync" && fault_is_number "$timeout" || fault_usage_die "--sim-sync-s/--timeout-s must be numbers"
"$(fault_bin tether-canutil)" spoof "$bus" --id "${id#0x}" --follow --counter-delta "$delta" --count "$count" \
  --timeout-s "$timeout" --sim-sync-s "$sync" "${payload[@]}" "${trigger[@]}" | fault_relay_injector forge "$id" ||
  fault_die "forging failed (is traffic of id $id on $bus?)" 1
