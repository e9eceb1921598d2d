#!/usr/bin/env bash
# The fault scripts: a fault is undone when the script is stopped (SIGTERM) or its duration
# ends, bad arguments give one line and exit 2, and a missing gateway gives exit 1; a fault
# given --gw prints one JSON line with the gateway's simulation time.
set -uo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
S=$ROOT/scripts
fail=0
check() { if eval "$2"; then echo "ok: $1"; else echo "FAIL: $1"; fail=1; fi; }
# wait_for WHAT 'COND': polls COND every 50 ms until it holds; after 30 s of wall time (a loaded
# host starts processes late; nothing here is a timing check) a FAIL naming WHAT.
wait_for() {
  local end=$((SECONDS + 30))
  until eval "$2"; do
    ((SECONDS < end)) || { echo "FAIL: $1 (not within 30 s)"; fail=1; return 1; }
    sleep 0.05
  done
}
work=$(mktemp -d)
export TETHER_BUS_DIR=$work/bus
source "$ROOT/scripts/lib/fault-common.sh"; trap - EXIT INT TERM
GW=$(fault_bin tether-gw)
"$GW" --a unix:fa --b unix:fb --control "$work/gw.sock" >"$work/gw.log" 2>&1 &
gwpid=$!
wait_for "the gateway's control socket" '[[ -S $work/gw.sock ]]'
stat() { "$GW" ctl "$work/gw.sock" stats; }
rules() { "$GW" ctl "$work/gw.sock" rules; }

# the gateway's simulation clock: one SensorTime (0x112, sim_time_s 1234.567, encoded with the
# codec as in tests/scripts/fault_injectors_sim_time.sh) from the plant's side
"$(fault_bin tether-canutil)" send unix:fb 112#00330070682D0100 >/dev/null
wait_for "the gateway saw the SensorTime" '[[ $(stat) == *"sim_t=1234.567"* ]]'

# partition held until SIGTERM, then restored
setsid "$S/fault-partition.sh" --gw "$work/gw.sock" >"$work/p.log" 2>&1 &
p=$!
wait_for "the partition's JSON line" 'grep -qs "^{" "$work/p.log"'  # the fault is in effect
check "partition cuts both directions" '[[ $(stat) == *"cut_ab=1 cut_ba=1"* ]]'
kill -TERM $p; wait $p
check "partition restored after SIGTERM" '[[ $(stat) == *"cut_ab=0 cut_ba=0"* ]]'
check "partition says how to undo" 'grep -q "undo: " "$work/p.log"'
# json_line LOG KEY: the value of KEY in the log's one JSON line (exit 1 unless exactly one)
json_line() {
  [[ $(grep -c '^{' "$1") == 1 ]] || return 1
  grep '^{' "$1" | /usr/bin/python3 -c 'import json, sys; print(json.dumps(json.loads(sys.stdin.read())[sys.argv[1]]))' "$2"
}
check "partition prints one JSON line: fault, target, the gateway's sim time, undo" \
  '[[ $(json_line "$work/p.log" fault) == "\"partition\"" && $(json_line "$work/p.log" target) == "\"both\"" &&
     $(json_line "$work/p.log" sim_time_s) == 1234.567 && $(json_line "$work/p.log" time_source) == "\"gateway\"" &&
     $(json_line "$work/p.log" undo) == *"restore both"* ]]'

# drop rule: present while held (until SIGTERM: a timed hold could end before the listing on a
# loaded host), removed on SIGTERM
"$S/fault-drop.sh" --gw "$work/gw.sock" --id 0x111 --p 0.5 >"$work/dh.log" 2>&1 &
d=$!
wait_for "the held drop rule's 'holding' line" 'grep -qs "holding" "$work/dh.log"'
check "drop rule installed" '[[ $(rules) == *"drop id=0x111"* ]]'
kill -TERM $d; wait $d
check "drop rule removed after SIGTERM" '[[ $(rules) == "ok 0 rules" ]]'
# timed drop rule: accepted by the gateway, held for its duration, removed at the end (the
# script's own exit, no signal)
"$S/fault-drop.sh" --gw "$work/gw.sock" --id 0x110 --p 0.5 --duration-s 0.5 >"$work/d.log" 2>&1
rc=$?
check "timed drop rule accepted by the gateway and held 0.5 s" \
  '[[ $rc == 0 ]] && grep -q "gateway rule #[0-9]*: drop id=0x110" "$work/d.log" && grep -q "holding the fault for 0.5 s" "$work/d.log"'
check "drop rule removed after its duration" '[[ $(rules) == "ok 0 rules" ]]'
check "drop prints one JSON line naming the id and its undo" \
  '[[ $(json_line "$work/d.log" fault) == "\"drop\"" && $(json_line "$work/d.log" target) == "\"0x110\"" &&
     $(json_line "$work/d.log" undo) == *" del "* ]]'

# a node fault without a gateway: the time is unknown (null)
sleep 30 & victim=$!
"$S/fault-node.sh" freeze --pid $victim --duration-s 0.1 >"$work/n.log" 2>&1
check "freeze without --gw: JSON line with sim_time_s null, process continued" \
  '[[ $(json_line "$work/n.log" fault) == "\"freeze\"" && $(json_line "$work/n.log" sim_time_s) == null &&
     $(ps -o stat= -p $victim) != T* ]]'
kill $victim; wait $victim 2>/dev/null

# bad input: exit 2, one line on stderr
for cmd in "fault-drop.sh --gw $work/gw.sock" "fault-drop.sh --id zz --gw $work/gw.sock" "fault-delay.sh --id 110" \
           "fault-partition.sh --dir up" "fault-node.sh bogus" "fault-sensor.sh --bus unix:x wobble" \
           "fault-actuator.sh --bus unix:x sideways" "fault-flood.sh" "fault-spoof.sh --bus unix:x" \
           "fault-busdown.sh" "fault-replay.sh" "fault-dup.sh --frobnicate" "fault-reorder.sh --gw x" \
           "fault-flip.sh --id 110 --duration-s abc" \
           "fault-drop.sh --gw $work/gw.sock --id" "fault-flip.sh --cangw vcan0" "fault-node.sh freeze --pid-file" \
           "fault-sensor.sh --bus unix:x hold --value-deg" "fault-spoof.sh --bus" "fault-busdown.sh --duration-s"; do
  err=$("$S"/$cmd 2>&1 >/dev/null); rc=$?
  check "bad args exit 2: $cmd" '[[ $rc == 2 && $(printf "%s\n" "$err" | wc -l) == 1 ]]'
done
"$S/fault-drop.sh" --gw "$work/none.sock" --id 110 >/dev/null 2>&1; rc=$?
check "missing gateway exits 1" '[[ $rc == 1 ]]'
"$S/fault-node.sh" freeze --pid 999999 >/dev/null 2>&1; rc=$?
check "dead pid exits 1" '[[ $rc == 1 ]]'

kill -INT $gwpid; wait $gwpid
check "gateway prints its counters summary on SIGINT" 'grep -q "tether-gw: stopped; rx_ab=" "$work/gw.log"'
rm -rf "$work"
exit $fail
