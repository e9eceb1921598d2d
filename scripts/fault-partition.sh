#!/usr/bin/env bash
# Partition: cuts the tether-gw link between the controller's bus and the plant's bus.
#   scripts/fault-partition.sh --gw /tmp/gw.sock [--dir ab|ba|both] [--duration-s 5]
# Undo: restores the link. (Also: kill -USR1 / -USR2 GW_PID cuts / restores both directions.)
set -euo pipefail
source "$(dirname "$0")/lib/fault-common.sh"
dir=both dur=0
while (($#)); do
  fault_need_value "$@"
  case $1 in
    --gw) FAULT_GW_SOCK=$2; shift 2 ;;
    --dir) dir=$2; shift 2 ;;
    --duration-s) dur=$2; shift 2 ;;
    -h|--help) sed -n '2,4p' "$0"; exit 0 ;;
    *) fault_usage_die "unknown argument '$1'" ;;
  esac
done
[[ $dir =~ ^(ab|ba|both)$ ]] || fault_usage_die "--dir must be ab, ba or both"
fault_is_number "$dur" || fault_usage_die "--duration-s must be a number of seconds"
fault_gw cut "$dir" >/dev/null
fault_on_undo "'$(fault_bin tether-gw)' ctl '$FAULT_GW_SOCK' restore $dir >/dev/null"
fault_say "link cut ($dir)"
fault_report partition "" "$dir"
fault_hold "$dur"
