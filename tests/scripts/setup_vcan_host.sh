#!/usr/bin/env bash
# Host test (no label). scripts/setup-vcan.sh either gives this host up vcan0/vcan1 (and is
# idempotent), or fails with the documented status and a message that explains why and names the
# alternatives. Which of the two must happen is decided independently of the script: a host whose
# AF_CAN socket() fails with EAFNOSUPPORT can never succeed, and must get status 3.
set -u
ROOT=${1:?usage: setup_vcan_host.sh REPO_ROOT}
fail() { echo "FAIL: $*" >&2; exit 1; }
af=$(/usr/bin/python3 -c '
import errno, socket
try:
    socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW).close(); print("ok")
except OSError as e:
    print(errno.errorcode.get(e.errno, e.errno))') || fail "python3 AF_CAN probe did not run"
out=$("$ROOT/scripts/setup-vcan.sh" 2>&1); rc=$?
echo "setup-vcan.sh -> status $rc, AF_CAN probe: $af"
echo "$out" | sed 's/^/  | /'
if [[ $rc -eq 0 ]]; then
  [[ $af == ok ]] || fail "setup-vcan.sh succeeded although AF_CAN sockets fail with $af"
  for i in vcan0 vcan1; do
    [[ $(cat /sys/class/net/$i/type 2>/dev/null) == 280 ]] || fail "status 0 but $i is not a CAN link"
    (( $(cat /sys/class/net/$i/flags) & 1 )) || fail "status 0 but $i is not up"
  done
  out2=$("$ROOT/scripts/setup-vcan.sh" 2>&1) || fail "second run (idempotence) failed: $out2"
  grep -q 'vcan0: already up' <<<"$out2" || fail "second run did not report vcan0 as already up: $out2"
  echo "OK: this host has vcan; setup-vcan.sh created/kept vcan0 and vcan1 and is idempotent"
  exit 0
fi
grep -qF 'scripts/vcan-vm.sh' <<<"$out" || fail "failure message does not mention scripts/vcan-vm.sh"
grep -qF 'unix:' <<<"$out" || fail "failure message does not mention the unix: bus"
if [[ $af == EAFNOSUPPORT ]]; then
  [[ $rc -eq 3 ]] || fail "kernel without CAN must give status 3, got $rc"
  grep -q 'no CAN support' <<<"$out" || fail "message does not say the kernel has no CAN support"
  grep -q 'EAFNOSUPPORT' <<<"$out" || fail "message does not name EAFNOSUPPORT"
  if [[ $(id -u) -eq 0 ]]; then
    grep -q 'Unknown device type' <<<"$out" || fail "as root, the message should quote ip's 'Unknown device type'"
  fi
  echo "OK: no CAN in this kernel, and setup-vcan.sh says so (status 3) and names the alternatives"
  exit 0
fi
[[ $rc -eq 3 || $rc -eq 4 ]] || fail "unexpected status $rc"
if [[ $rc -eq 4 ]]; then grep -q 'needs root' <<<"$out" || fail "status 4 without 'needs root'"; fi
if [[ $rc -eq 3 ]]; then grep -q 'no vcan driver' <<<"$out" || fail "status 3 without 'no vcan driver'"; fi
echo "OK: setup-vcan.sh failed with status $rc and a clear reason"
