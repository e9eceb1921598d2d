#!/usr/bin/env bash
# Label vcan. vcan0 and vcan1 exist, are CAN links (ARPHRD_CAN = 280) of kind vcan, and are up.
set -u
fail() { echo "FAIL: $*" >&2; exit 1; }
for i in vcan0 vcan1; do
  d=/sys/class/net/$i
  [[ -d $d ]] || fail "$i does not exist"
  [[ $(cat "$d/type") == 280 ]] || fail "$i has link type $(cat "$d/type"), not ARPHRD_CAN (280)"
  flags=$(cat "$d/flags")
  (( flags & 1 )) || fail "$i is not up (flags $flags)"
  ip -details link show dev "$i" | tail -n +2 | grep -qE '^[[:space:]]+vcan( |$)' ||
    fail "$i is not of kind vcan: $(ip -details link show dev "$i")"
  [[ $(cat "$d/mtu") == 16 || $(cat "$d/mtu") == 72 ]] || fail "$i has MTU $(cat "$d/mtu"), not a CAN MTU"
done
echo "OK: vcan0 and vcan1 are up vcan links"
