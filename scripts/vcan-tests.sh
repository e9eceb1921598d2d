#!/usr/bin/env bash
# Run the ctest tests labelled vcan (they need a real SocketCAN interface) and write JUnit XML.
#
#   scripts/vcan-tests.sh BUILD_DIR JUNIT_XML
#
# Natively when vcan0 and vcan1 exist or scripts/setup-vcan.sh can create them; otherwise inside
# a qemu VM with real vcan (scripts/vcan-vm.sh). FAILS, never skips: when neither works, when
# BUILD_DIR holds no test labelled vcan, or when JUnit XML was not produced.
# VCAN_TESTS_MODE=auto|native|vm forces a way (default auto); VCAN_VM_TIMEOUT (default 900 s)
# bounds the VM run. ctest runs the tests one at a time: they share vcan0.
set -uo pipefail
PROG=vcan-tests.sh
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)

fail() { echo "$PROG: FAILED: $*" >&2; exit 1; }
[[ $# -eq 2 ]] || { echo "usage: scripts/vcan-tests.sh BUILD_DIR JUNIT_XML" >&2; exit 2; }
command -v ctest >/dev/null 2>&1 || fail "ctest not found (apt-get install cmake)"
[[ -d $1 ]] || fail "build folder '$1' does not exist (configure and build first)"
BUILD=$(cd -- "$1" && pwd -P)
[[ -f $BUILD/CTestTestfile.cmake ]] || fail "$BUILD has no CTestTestfile.cmake: not a configured CMake build folder"
junit_dir=$(dirname -- "$2")
mkdir -p -- "$junit_dir" || fail "cannot create $junit_dir"
JUNIT=$(cd -- "$junit_dir" && pwd -P)/$(basename -- "$2")
rm -f -- "$JUNIT"
mode=${VCAN_TESTS_MODE:-auto}
[[ $mode =~ ^(auto|native|vm)$ ]] || fail "VCAN_TESTS_MODE must be auto, native or vm, not '$mode'"

listing=$(ctest --test-dir "$BUILD" -L vcan -N 2>&1) || fail "ctest -N in $BUILD failed: $listing"
count=$(sed -n 's/^Total Tests: *\([0-9]*\).*/\1/p' <<<"$listing")
if [[ -z $count || $count -eq 0 ]]; then
  fail "no tests labelled vcan in $BUILD (ctest -L vcan finds none): nothing would check real CAN; build the project's tests there first"
fi

ctest_args=(-L vcan --output-on-failure --no-tests=error)
if [[ $mode == auto || $mode == native ]]; then
  if setup_msg=$("$ROOT/scripts/setup-vcan.sh" vcan0 vcan1 2>&1); then
    echo "$PROG: running $count vcan tests NATIVELY on this host's vcan0/vcan1"
    ctest --test-dir "$BUILD" "${ctest_args[@]}" --output-junit "$JUNIT"
    rc=$?
    [[ -s $JUNIT ]] || fail "ctest wrote no JUnit XML to $JUNIT (ctest status $rc)"
    [[ $rc -eq 0 ]] || fail "vcan tests failed natively (ctest status $rc); JUnit XML: $JUNIT"
    echo "$PROG: all $count vcan tests passed natively"
    exit 0
  fi
  if [[ $mode == native ]]; then
    echo "$setup_msg" >&2
    fail "VCAN_TESTS_MODE=native but this host cannot have vcan0 (see above)"
  fi
  reason=$(grep -m1 -E 'cannot|needs root|not a vcan' <<<"$setup_msg" | sed 's/^setup-vcan.sh: //')
  echo "$PROG: no vcan on this host (${reason:-scripts/setup-vcan.sh failed}); running $count vcan tests INSIDE A QEMU VM (scripts/vcan-vm.sh)"
else
  echo "$PROG: VCAN_TESTS_MODE=vm: running $count vcan tests INSIDE A QEMU VM (scripts/vcan-vm.sh)"
fi

# In the VM only the build folder (and the VM's own tmpfs /tmp) is writable: ctest writes the
# JUnit file into the build folder, and we copy it to JUNIT_XML afterwards.
vm_junit=$BUILD/Testing/vcan-tests-vm.xml
mkdir -p "$BUILD/Testing" && rm -f "$vm_junit"
"$ROOT/scripts/vcan-vm.sh" --timeout "${VCAN_VM_TIMEOUT:-900}" --results "$BUILD" -- \
  ctest --test-dir "$BUILD" "${ctest_args[@]}" --output-junit "$vm_junit"
rc=$?
[[ $rc -eq 124 ]] && fail "the VM run timed out (VCAN_VM_TIMEOUT=${VCAN_VM_TIMEOUT:-900} s)"
[[ $rc -eq 125 ]] && fail "the VM could not run the tests (see the messages above from vcan-vm.sh)"
[[ -s $vm_junit ]] || fail "ctest in the VM wrote no JUnit XML (status $rc)"
cp -f -- "$vm_junit" "$JUNIT" || fail "cannot copy $vm_junit to $JUNIT"
[[ $rc -eq 0 ]] || fail "vcan tests failed in the VM (ctest status $rc); JUnit XML: $JUNIT"
echo "$PROG: all $count vcan tests passed in the VM"
exit 0
