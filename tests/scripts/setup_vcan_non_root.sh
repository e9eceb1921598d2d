#!/usr/bin/env bash
# Host test (no label). Run as an unprivileged user, scripts/setup-vcan.sh for an interface that
# does not exist fails and says that root is needed (status 4), or status 3 with both reasons on
# a kernel without CAN; it never claims success. Bad names are refused with status 2.
# It does not depend on the checkout's parent folders being open to other users.
set -u
ROOT=${1:?usage: setup_vcan_non_root.sh REPO_ROOT}
fail() { echo "FAIL: $*" >&2; exit 1; }
ifc=vcantst$$
ifc=${ifc:0:15}
[[ ! -e /sys/class/net/$ifc ]] || fail "$ifc exists already"
if [[ $(id -u) -eq 0 ]]; then
  command -v setpriv >/dev/null || fail "setpriv missing (util-linux)"
  run=(setpriv --reuid=65534 --regid=65534 --clear-groups)
else
  run=()
fi
# The unprivileged user runs a copy in a world-readable folder of /tmp: the checkout may sit
# inside a folder other users cannot enter (mode 0700, as mktemp -d and many homes make).
# setup-vcan.sh sources nothing, so the script alone is enough.
copy=$(mktemp -d /tmp/setup-vcan-test.XXXXXX) || fail "cannot create a folder in /tmp"
trap 'rm -rf "$copy"' EXIT
cp "$ROOT/scripts/setup-vcan.sh" "$copy/" && chmod 755 "$copy" "$copy/setup-vcan.sh" || fail "cannot copy setup-vcan.sh to $copy"
"${run[@]}" test -x "$copy/setup-vcan.sh" || fail "$copy/setup-vcan.sh is not executable for the unprivileged user"
out=$("${run[@]}" "$copy/setup-vcan.sh" "$ifc" 2>&1); rc=$?
echo "$out" | sed 's/^/  | /'
[[ ! -e /sys/class/net/$ifc ]] || fail "an unprivileged run created $ifc"
grep -q "creating $ifc needs root" <<<"$out" || fail "message does not say that creating $ifc needs root"
if [[ -e /proc/net/can || $rc -eq 4 ]]; then
  [[ $rc -eq 4 ]] || fail "expected status 4 (not permitted), got $rc"
else
  [[ $rc -eq 3 || $rc -eq 4 ]] || fail "expected status 3 or 4, got $rc"
  if [[ $rc -eq 3 ]]; then grep -q 'no CAN support' <<<"$out" || fail "status 3 without the kernel reason"; fi
fi
out=$("$ROOT/scripts/setup-vcan.sh" 'bad name!' 2>&1); rc=$?
[[ $rc -eq 2 ]] || fail "a bad interface name gave status $rc, not 2"
grep -q 'not a valid interface name' <<<"$out" || fail "bad name message unclear: $out"
echo "OK: unprivileged setup-vcan.sh refuses clearly; bad names get status 2"
