#!/usr/bin/env bash
# The fault scripts: a fault is undone when the script is stopped (SIGTERM) or its duration
# ends, bad arguments give one line and exit 2, and a missing gateway gives exit 1.
set -uo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
S=$ROOT/scripts
fail=0
check() { if eval "$2"; then echo "ok: $1"; else echo "FAIL: $1"; fail=1; fi; }
work=$(mktemp -d)
export TETHER_BUS_DIR=$work/bus
source "$ROOT/scripts/lib/fault-common.sh"; trap - EXIT INT TERM
GW=$(fault_bin tether-gw)
"$GW" --a unix:fa --b unix:fb --control "$work/gw.sock" >"$work/gw.log" 2>&1 &
gwpid=$!
for _ in $(seq 50); do [[ -S $work/gw.sock ]] && break; sleep 0.05; done
stat() { "$GW" ctl "$work/gw.sock" stats; }
rules() { "$GW" ctl "$work/gw.sock" rules; }

# partition held until SIGTERM, then restored
setsid "$S/fault-partition.sh" --gw "$work/gw.sock" >"$work/p.log" 2>&1 &
p=$!
for _ in $(seq 50); do grep -q "link cut" "$work/p.log" && break; sleep 0.05; done
check "partition cuts both directions" '[[ $(stat) == *"cut_ab=1 cut_ba=1"* ]]'
kill -TERM $p; wait $p
check "partition restored after SIGTERM" '[[ $(stat) == *"cut_ab=0 cut_ba=0"* ]]'
check "partition says how to undo" 'grep -q "undo: " "$work/p.log"'

# timed drop rule: present while held, removed at the end
"$S/fault-drop.sh" --gw "$work/gw.sock" --id 0x110 --p 0.5 --duration-s 0.5 >"$work/d.log" 2>&1 &
d=$!
for _ in $(seq 50); do grep -q "holding" "$work/d.log" && break; sleep 0.05; done
check "drop rule installed" '[[ $(rules) == *"drop id=0x110"* ]]'
wait $d
check "drop rule removed after its duration" '[[ $(rules) == "ok 0 rules" ]]'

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
