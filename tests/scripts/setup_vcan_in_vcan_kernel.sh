#!/usr/bin/env bash
# Label vcan (runs where the kernel has vcan: natively or in the VM, as root). setup-vcan.sh keeps
# existing vcan0/vcan1 (idempotent), really creates a new interface, brings a downed one back up,
# and refuses to touch an interface that is not vcan.
set -u
ROOT=${1:?usage: setup_vcan_in_vcan_kernel.sh REPO_ROOT}
fail() { echo "FAIL: $*" >&2; exit 1; }
[[ $(id -u) -eq 0 ]] || fail "needs root (the VM runs tests as root)"
[[ -e /sys/class/net/vcan0 ]] || fail "no vcan0: run with scripts/vcan-tests.sh"
out=$("$ROOT/scripts/setup-vcan.sh" 2>&1) || fail "setup-vcan.sh with vcan0/vcan1 present failed: $out"
grep -q 'vcan0: already up' <<<"$out" && grep -q 'vcan1: already up' <<<"$out" || fail "did not report both as already up: $out"
ifc=vcant$$; ifc=${ifc:0:15}
trap 'ip link del dev "$ifc" 2>/dev/null' EXIT
out=$("$ROOT/scripts/setup-vcan.sh" "$ifc" 2>&1) || fail "creating $ifc failed: $out"
grep -q "$ifc: created and up" <<<"$out" || fail "no 'created and up' for $ifc: $out"
[[ $(cat /sys/class/net/$ifc/type) == 280 ]] || fail "$ifc is not a CAN link"
(( $(cat /sys/class/net/$ifc/flags) & 1 )) || fail "$ifc is not up"
ip link set down dev "$ifc" || fail "ip link set down failed"
out=$("$ROOT/scripts/setup-vcan.sh" "$ifc" 2>&1) || fail "bringing $ifc up failed: $out"
grep -q "$ifc: brought up" <<<"$out" || fail "no 'brought up' for $ifc: $out"
(( $(cat /sys/class/net/$ifc/flags) & 1 )) || fail "$ifc is still down"
out=$("$ROOT/scripts/setup-vcan.sh" lo 2>&1); rc=$?
[[ $rc -eq 1 ]] && grep -q 'not a vcan interface' <<<"$out" || fail "lo: expected status 1 and 'not a vcan interface', got $rc: $out"
echo "OK: setup-vcan.sh is idempotent, creates, raises, and leaves non-vcan links alone"
