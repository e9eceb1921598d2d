#!/usr/bin/env bash
# Label vm (may boot the VM). scripts/vcan-tests.sh runs exactly the vcan-labelled tests of a build
# folder (natively if this host has vcan, else in the VM), says which way, writes JUnit XML, and
# fails when one of them fails.
set -u
ROOT=${1:?}; WORK=${2:?}
fail() { echo "FAIL: $*" >&2; exit 1; }
rm -rf "$WORK"; mkdir -p "$WORK/build" || fail "mkdir $WORK"
cat > "$WORK/build/CTestTestfile.cmake" <<'CT'
add_test(sees_vcan0 "/bin/sh" "-c" "test \"$(cat /sys/class/net/vcan0/type)\" = 280")
set_tests_properties(sees_vcan0 PROPERTIES LABELS "vcan")
add_test(fails_on_purpose "/bin/sh" "-c" "echo deliberate failure; exit 1")
set_tests_properties(fails_on_purpose PROPERTIES LABELS "vcan")
add_test(not_a_vcan_test "/bin/false")
set_tests_properties(not_a_vcan_test PROPERTIES LABELS "unit")
CT
"$ROOT/scripts/vcan-tests.sh" "$WORK/build" "$WORK/out/junit.xml" > "$WORK/log.txt" 2>&1; rc=$?
cat "$WORK/log.txt"
[[ $rc -ne 0 ]] || fail "a failing vcan test did not make vcan-tests.sh fail"
grep -qE 'running 2 vcan tests (NATIVELY|INSIDE A QEMU VM)' "$WORK/log.txt" || fail "it does not say which way it ran"
grep -q 'FAILED: vcan tests failed' "$WORK/log.txt" || fail "no clear failure line"
x=$WORK/out/junit.xml
[[ -s $x ]] || fail "no JUnit XML at $x"
grep -q 'tests="2"' "$x" || fail "JUnit XML does not count exactly the 2 vcan tests: $(head -c 400 "$x")"
grep -q 'failures="1"' "$x" || fail "JUnit XML does not record 1 failure"
grep -q 'name="sees_vcan0"' "$x" && ! grep -q 'name="not_a_vcan_test"' "$x" || fail "wrong tests in the JUnit XML"
grep -A3 'name="sees_vcan0"' "$x" | grep -q 'status="run"' || fail "sees_vcan0 did not pass"
echo "OK: vcan-tests.sh ran exactly the vcan tests, reported the way, wrote JUnit, propagated the failure"
