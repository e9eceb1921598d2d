#!/usr/bin/env bash
# Label vcan. Frames sent with cansend on vcan0 reach candump on vcan0 byte for byte (standard and
# extended identifiers), in candump's -L log format, and do not leak onto vcan1.
set -u
fail() { echo "FAIL: $*" >&2; exit 1; }
for t in candump cansend timeout; do
  command -v $t >/dev/null || fail "$t missing (apt-get install can-utils coreutils)"
done
for i in vcan0 vcan1; do
  [[ -e /sys/class/net/$i ]] || fail "no $i here: run the vcan tests with scripts/vcan-tests.sh (natively or in the VM)"
done
tmp=$(mktemp -d)
p0=; p1=
trap 'kill $p0 $p1 2>/dev/null; rm -rf "$tmp"' EXIT
timeout 30 candump -L vcan0 > "$tmp/0.log" & p0=$!
timeout 30 candump -L vcan1 > "$tmp/1.log" & p1=$!

# candump opens its socket asynchronously: send a probe until each dump has seen one (bounded).
sync_on() {  # $1 = interface, $2 = log
  for _ in $(seq 1 100); do
    cansend "$1" 7FF#A5 || fail "cansend $1 failed"
    grep -q " $1 7FF#A5\$" "$2" && return 0
    sleep 0.05
  done
  fail "candump on $1 saw none of 100 probe frames"
}
wait_for() {  # $1 = regex, $2 = log
  for _ in $(seq 1 100); do grep -qE "$1" "$2" && return 0; sleep 0.05; done
  return 1
}
sync_on vcan0 "$tmp/0.log"
sync_on vcan1 "$tmp/1.log"

cansend vcan0 123#DEADBEEF01020304 || fail "cansend 123# failed"
cansend vcan0 1ABCDEF0#11 || fail "cansend extended failed"
cansend vcan0 456#R || fail "cansend RTR failed"
wait_for ' vcan0 456#R$' "$tmp/0.log" || { cat "$tmp/0.log" >&2; fail "candump vcan0 did not see the RTR frame"; }
cansend vcan1 7FE#5A || fail "cansend vcan1 marker failed"
wait_for ' vcan1 7FE#5A$' "$tmp/1.log" || fail "candump vcan1 did not see its marker"

grep -qE '^\([0-9]+\.[0-9]{6}\) vcan0 123#DEADBEEF01020304$' "$tmp/0.log" ||
  { cat "$tmp/0.log" >&2; fail "standard frame 123#DEADBEEF01020304 not logged exactly"; }
grep -qE '^\([0-9]+\.[0-9]{6}\) vcan0 1ABCDEF0#11$' "$tmp/0.log" ||
  { cat "$tmp/0.log" >&2; fail "extended frame 1ABCDEF0#11 not logged exactly"; }
if grep -qE '123#|1ABCDEF0#|456#' "$tmp/1.log"; then
  cat "$tmp/1.log" >&2; fail "frames sent on vcan0 showed up on vcan1"
fi
echo "OK: candump saw cansend's frames on vcan0 ($(wc -l < "$tmp/0.log") lines), none leaked to vcan1"
