#!/usr/bin/env bash
# Sensor faults through the plant's fault-injection frame (FaultInject 0x210, tether-fault):
#   scripts/fault-sensor.sh --bus unix:plant KIND [--value RAD | --value-deg DEG] [--duration-s 30]
#   KIND: stuck (value), hold, bias (value), noise (sigma), nan, range (value), dropout
# Undo: tether-fault --bus BUS KIND --clear.
set -euo pipefail
source "$(dirname "$0")/lib/fault-common.sh"
bus="" kind="" val=() dur=0
while (($#)); do
  fault_need_value "$@"
  case $1 in
    --bus) bus=$2; shift 2 ;;
    --value|--value-deg) val=("$1" "$2"); shift 2 ;;
    --duration-s) dur=$2; shift 2 ;;
    -h|--help) sed -n '2,5p' "$0"; exit 0 ;;
    -*) fault_usage_die "unknown argument '$1'" ;;
    *) kind=$1; shift ;;
  esac
done
[[ -n $bus ]] || fault_usage_die "--bus SPEC is required"
[[ $kind =~ ^(stuck|hold|bias|noise|nan|range|dropout)$ ]] || fault_usage_die "KIND must be stuck, hold, bias, noise, nan, range or dropout"
fault_is_number "$dur" || fault_usage_die "--duration-s must be a number of seconds"
tf=$(fault_bin tether-fault)
"$tf" --bus "$bus" "$kind" "${val[@]}" | fault_tool_json_to_stderr || exit 1
fault_on_undo "'$tf' --bus '$bus' '$kind' --clear"
fault_report sensor "$kind" "$bus"
fault_hold "$dur"
