#!/usr/bin/env bash
# Bus down and up.
#   vcan:      scripts/fault-busdown.sh --bus vcan0 [--duration-s 3]      (ip link set vcan0 down / up)
#   unix bus:  scripts/fault-busdown.sh --bus unix:NAME --gw /tmp/gw.sock [--duration-s 3]
# The unix bus has no link state; its equivalent is the gateway cut in both directions (every
# frame between the two halves is lost, exactly what a downed vcan does to its nodes' traffic;
# the nodes' sends still succeed locally, whereas on a downed vcan they fail with ENETDOWN).
# With --gw on vcan too, the JSON line carries the gateway's simulation time.
# Undo: ip link set IF up / restore the gateway link.
set -euo pipefail
source "$(dirname "$0")/lib/fault-common.sh"
bus="" dur=0
while (($#)); do
  fault_need_value "$@"
  case $1 in
    --bus) bus=$2; shift 2 ;;
    --gw) FAULT_GW_SOCK=$2; shift 2 ;;
    --duration-s) dur=$2; shift 2 ;;
    -h|--help) sed -n '2,9p' "$0"; exit 0 ;;
    *) fault_usage_die "unknown argument '$1'" ;;
  esac
done
[[ -n $bus ]] || fault_usage_die "--bus SPEC is required"
fault_is_number "$dur" || fault_usage_die "--duration-s must be a number of seconds"
if fault_is_socketcan "$bus"; then
  ip link show "$bus" >/dev/null 2>&1 || fault_die "no interface $bus (scripts/setup-vcan.sh, or run inside scripts/vcan-vm.sh)" 1
  ip link set "$bus" down || fault_die "ip link set $bus down failed (root needed)" 1
  fault_on_undo "ip link set $bus up"
  fault_say "interface $bus is down"
else
  fault_gw cut both >/dev/null
  fault_on_undo "'$(fault_bin tether-gw)' ctl '$FAULT_GW_SOCK' restore both >/dev/null"
  fault_say "unix bus $bus: gateway link cut (bus-down equivalent)"
fi
fault_report busdown "" "$bus"
fault_hold "$dur"
