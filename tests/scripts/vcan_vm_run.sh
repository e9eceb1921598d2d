#!/usr/bin/env bash
# Label vm (boots the VM: ~6-15 s per case). scripts/vcan-vm.sh passes back the command's exit
# status, stdout and stderr (separately), runs it in the caller's cwd with the passed-through
# environment, real vcan0/vcan1, a read-only host root, a writable --results folder at the same
# path and a private tmpfs /tmp; --timeout kills the VM with status 124.
#   vcan_vm_run.sh REPO_ROOT WORK_DIR CASE    CASE = streams | false (+ live output) | timeout
set -u
ROOT=${1:?}; WORK=${2:?}; CASE=${3:?}
fail() { echo "FAIL: $*" >&2; exit 1; }
VM=$ROOT/scripts/vcan-vm.sh
rm -rf "$WORK"; mkdir -p "$WORK/results" || fail "cannot create $WORK"
cd "$WORK" || fail "cd $WORK"
case $CASE in
  streams)
    # shellcheck disable=SC2016
    script='echo "to-stdout cwd=$PWD"; echo to-stderr >&2
      echo "env=$TETHER_TEST_TOKEN/$VCAN_VM/${NOT_PASSED-unset}"
      test -e /sys/class/net/vcan0 && test -e /sys/class/net/vcan1 && echo vcans-present
      echo written > results/from-vm && echo results-writable
      touch "$0.ro-check" 2>/dev/null && echo root-WRITABLE || echo root-read-only
      echo tmp > /tmp/vcan-vm-tmp-check && echo tmp-writable
      exit 3'
    rm -f /tmp/vcan-vm-tmp-check
    TETHER_TEST_TOKEN=tok42 NOT_PASSED=x "$VM" --timeout 120 --results "$WORK/results" -- \
      bash -c "$script" "$ROOT/scripts/vcan-vm.sh" > out.txt 2> err.txt
    rc=$?
    echo "--- stdout"; cat out.txt; echo "--- stderr"; cat err.txt
    [[ $rc -eq 3 ]] || fail "exit 3 in the VM came back as $rc"
    grep -qx "to-stdout cwd=$WORK" out.txt || fail "stdout/cwd not passed back"
    grep -qx to-stderr err.txt || fail "stderr not passed back"
    ! grep -q to-stderr out.txt || fail "stderr mixed into stdout"
    grep -qx 'env=tok42/1/unset' out.txt || fail "environment not as documented (TETHER_* passed, others not)"
    grep -qx vcans-present out.txt || fail "vcan0/vcan1 missing in the VM"
    grep -qx results-writable out.txt && [[ $(cat results/from-vm 2>/dev/null) == written ]] ||
      fail "the --results folder was not writable at the same path"
    grep -qx root-read-only out.txt || fail "the host root was writable from the VM"
    [[ ! -e $ROOT/scripts/vcan-vm.sh.ro-check ]] || fail "the VM wrote into the repository"
    grep -qx tmp-writable out.txt || fail "/tmp not writable in the VM"
    [[ ! -e /tmp/vcan-vm-tmp-check ]] || fail "the VM's /tmp is the host's /tmp"
    ;;
  false)
    # 'false' fails with status 1, and output streams while the command runs: the line printed
    # 2 s before the end arrives on the host at least 1 s before the last one (not all at exit).
    "$VM" --timeout 120 -- sh -c 'echo first; sleep 2; echo second; false' |
      while IFS= read -r line; do echo "$(date +%s.%N) $line"; done > stamped.txt
    rc=${PIPESTATUS[0]}
    cat stamped.txt
    [[ $rc -eq 1 ]] || fail "'false' in the VM came back as $rc, not 1"
    [[ $(awk '{print $2}' stamped.txt | tr '\n' ' ') == "first second " ]] || fail "output lines not passed back in order"
    awk 'NR == 1 { t1 = $1 } NR == 2 { t2 = $1 } END { exit !(t2 - t1 >= 1.0) }' stamped.txt ||
      fail "output was not streamed live (both lines arrived together)"
    ;;
  timeout)
    start=$SECONDS
    "$VM" --timeout 3 -- sleep 600 2> err.txt; rc=$?
    cat err.txt
    [[ $rc -eq 124 ]] || fail "--timeout 3 with sleep 600 gave status $rc, not 124"
    grep -q 'TIMEOUT' err.txt || fail "no TIMEOUT message"
    (( SECONDS - start < 60 )) || fail "the timeout did not stop the VM promptly"
    ;;
  *) fail "unknown case $CASE" ;;
esac
echo "OK: vcan-vm.sh $CASE"
