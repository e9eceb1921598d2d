#!/usr/bin/env bash
# Actuator faults through the plant's fault-injection frame (tether-fault):
#   scripts/fault-actuator.sh --bus unix:plant stuck --value OHM [--duration-s 30]   resistor stuck at OHM
#   scripts/fault-actuator.sh --bus unix:plant open [--duration-s 30]                stuck open circuit
# Undo: tether-fault --bus BUS res-stuck|res-open --clear.
set -euo pipefail
source "$(dirname "$0")/lib/fault-common.sh"
bus="" kind="" val=() dur=0
while (($#)); do
  fault_need_value "$@"
  case $1 in
    --bus) bus=$2; shift 2 ;;
    --value) val=(--value "$2"); shift 2 ;;
    --duration-s) dur=$2; shift 2 ;;
    -h|--help) sed -n '2,5p' "$0"; exit 0 ;;
    -*) fault_usage_die "unknown argument '$1'" ;;
    *) kind=$1; shift ;;
  esac
done
[[ -n $bus ]] || fault_usage_die "--bus SPEC is required"
case $kind in stuck) k=res-stuck ;; open) k=res-open ;; *) fault_usage_die "KIND must be stuck or open" ;; esac
fault_is_number "$dur" || fault_usage_die "--duration-s must be a number of seconds"
tf=$(fault_bin tether-fault)
"$tf" --bus "$bus" "$k" "${val[@]}" | fault_tool_json_to_stderr || exit 1
fault_on_undo "'$tf' --bus '$bus' $k --clear"
fault_report actuator "$k" "$bus"
fault_hold "$dur"
