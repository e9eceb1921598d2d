#!/usr/bin/env bash
# Host test (no label, no VM boot). Bad command lines of scripts/vcan-vm.sh and
# scripts/vcan-tests.sh get status 2 or a clear failure, before any VM starts.
set -u
ROOT=${1:?}; WORK=${2:?}
fail() { echo "FAIL: $*" >&2; exit 1; }
expect() {  # STATUS REGEX CMD...
  local want=$1 re=$2; shift 2
  local out rc
  out=$("$@" 2>&1); rc=$?
  [[ $rc -eq $want ]] || fail "'$*' gave status $rc, want $want: $out"
  grep -qE "$re" <<<"$out" || fail "'$*' said '$out', expected /$re/"
}
VM=$ROOT/scripts/vcan-vm.sh
expect 2 'no command given' "$VM"
expect 2 'no command given' "$VM" --
expect 2 'unexpected argument' "$VM" true
expect 2 'whole seconds' "$VM" --timeout abc -- true
expect 2 'whole seconds' "$VM" --timeout 0 -- true
expect 2 'needs a value' "$VM" --timeout
expect 2 'variable name' "$VM" --env 'A-B' -- true
expect 0 'usage:' "$VM" --help

T=$ROOT/scripts/vcan-tests.sh
rm -rf "$WORK"; mkdir -p "$WORK/novcan" "$WORK/empty"
expect 2 'usage' "$T"
expect 1 'does not exist' "$T" "$WORK/missing" "$WORK/x.xml"
expect 1 'not a configured CMake build folder' "$T" "$WORK/empty" "$WORK/x.xml"
cat > "$WORK/novcan/CTestTestfile.cmake" <<'CT'
add_test(plain_test "/bin/true")
set_tests_properties(plain_test PROPERTIES LABELS "unit")
CT
expect 1 'no tests labelled vcan' "$T" "$WORK/novcan" "$WORK/x.xml"
[[ ! -e $WORK/x.xml ]] || fail "a JUnit file was written for a failed run"
expect 1 'must be auto, native or vm' env VCAN_TESTS_MODE=sometimes "$T" "$WORK/novcan" "$WORK/x.xml"
echo "OK: bad usage refused with clear messages"
