#!/usr/bin/env bash
# scripts/fault-node.sh does not signal a process it cannot prove is the one its pid file was
# written for: a pid file older than the process (the pid was reused), or --expect NAME not in
# the process's command line, is refused with exit 1 and the process is left running; a fresh
# pid file of the right program still works. Usage: fault_node_stale_pid_file.sh REPO_ROOT WORK
set -uo pipefail
ROOT=$1 WORK=$2
S=$ROOT/scripts
rm -rf "$WORK"; mkdir -p "$WORK"
fail=0
check() { if eval "$2"; then echo "ok: $1"; else echo "FAIL: $1"; fail=1; fi; }
state() { awk '{ print $3 }' "/proc/$1/stat" 2>/dev/null; }  # R/S running or sleeping, T stopped

sleep 60 &
victim=$!
sleep 0.2
# A pid file written long before this process started: the pid it names was reused.
echo "$victim" >"$WORK/stale.pid"
touch -d '-10 minutes' "$WORK/stale.pid"
"$S/fault-node.sh" freeze --pid-file "$WORK/stale.pid" --duration-s 0.5 >"$WORK/stale.log" 2>&1
rc=$?
check "stale pid file refused with exit 1 (rc=$rc)" '((rc == 1))'
check "stale pid file: message says why" 'grep -q "stale" "$WORK/stale.log"'
check "stale pid file: the unrelated process was not stopped" '[[ $(state $victim) != T ]]'
"$S/fault-node.sh" kill --pid-file "$WORK/stale.pid" >"$WORK/stale-kill.log" 2>&1
check "stale pid file: kill refused, process alive" 'kill -0 $victim 2>/dev/null'

# A fresh pid file, but the wrong program.
echo "$victim" >"$WORK/fresh.pid"
"$S/fault-node.sh" freeze --pid-file "$WORK/fresh.pid" --expect tether-plant --duration-s 0.5 >"$WORK/expect.log" 2>&1
rc=$?
check "--expect tether-plant refuses a sleep (rc=$rc)" '((rc == 1))'
check "--expect: the process was not stopped" '[[ $(state $victim) != T ]]'

# A fresh pid file of the right program: frozen, then resumed.
"$S/fault-node.sh" freeze --pid-file "$WORK/fresh.pid" --expect sleep --duration-s 0.5 >"$WORK/ok.log" 2>&1 &
f=$!
for _ in $(seq 40); do [[ $(state $victim) == T ]] && break; sleep 0.05; done
check "fresh pid file of the expected program: frozen" '[[ $(state $victim) == T ]]'
wait $f
rc=$?
check "freeze ends with exit 0 (rc=$rc) and the process resumed" '((rc == 0)) && [[ $(state $victim) != T ]]'

kill "$victim" 2>/dev/null
wait "$victim" 2>/dev/null
exit $fail
