#!/usr/bin/env bash
# Flips payload bits of one frame identifier; the receiver's CRC must reject the frames.
#   through tether-gw (both bus kinds):
#     scripts/fault-flip.sh --gw /tmp/gw.sock --id 0x110 [--byte 3 --mask 0x01 | --bits 1] [--p 1] [--duration-s 10]
#   with the kernel's cangw between two vcan interfaces (vcan only, needs can-gw loaded):
#     scripts/fault-flip.sh --cangw vcan0 vcan1 --id 110 [--byte 3 --mask 01] [--duration-s 10]
#     (routes ID from SRC to DST with byte BYTE XORed by MASK; frames of other ids are not routed;
#     --gw SOCKET here only gives the JSON line the gateway's simulation time)
# Undo: removes the gateway rule / deletes the cangw rule.
set -euo pipefail
source "$(dirname "$0")/lib/fault-common.sh"
id="" byte="" mask="" bits=1 p=1 dur=0 src="" dst=""
while (($#)); do
  fault_need_value "$@"
  case $1 in
    --gw) FAULT_GW_SOCK=$2; shift 2 ;;
    --cangw) src=$2; dst=$3; shift 3 ;;
    --id) id=$2; shift 2 ;;
    --byte) byte=$2; shift 2 ;;
    --mask) mask=$2; shift 2 ;;
    --bits) bits=$2; shift 2 ;;
    --p) p=$2; shift 2 ;;
    --duration-s) dur=$2; shift 2 ;;
    -h|--help) sed -n '2,9p' "$0"; exit 0 ;;
    *) fault_usage_die "unknown argument '$1'" ;;
  esac
done
fault_is_hexid "$id" || fault_usage_die "--id ID (hex) is required"
fault_is_number "$dur" || fault_usage_die "--duration-s must be a number of seconds"
if [[ -n $src ]]; then
  command -v cangw >/dev/null || fault_die "cangw (can-utils) not installed" 1
  b=${byte:-1} m=${mask:-01}
  [[ $b =~ ^[0-7]$ ]] || fault_usage_die "--byte must be 0..7"
  m=${m#0x}
  xor=""
  for i in 0 1 2 3 4 5 6 7; do if [[ $i == "$b" ]]; then xor+=$(printf '%02X' $((16#$m))); else xor+=00; fi; done
  hid=$(printf '%03X' $((16#${id#0x})))
  args=(-s "$src" -d "$dst" -e -f "$hid:7FF" -m "XOR:D:$hid.8.$xor")
  cangw -A "${args[@]}" || fault_die "cangw -A ${args[*]} failed" 1
  fault_on_undo "cangw -D ${args[*]}"
  fault_say "cangw routes id $hid $src -> $dst with byte $b XOR 0x$m"
  fault_report flip cangw "$id"
else
  if [[ -n $byte ]]; then
    fault_gw_rule flip "id=$id" "byte=$byte" "mask=${mask:-0x01}" "p=$p"
  else
    fault_gw_rule flip "id=$id" "bits=$bits" "p=$p"
  fi
  fault_say "flipping bits of id $id (p=$p)"
  fault_report flip gateway "$id"
fi
fault_hold "$dur"
