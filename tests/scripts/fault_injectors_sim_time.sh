#!/usr/bin/env bash
# scripts/fault-spoof.sh, fault-flood.sh and fault-replay.sh on the unix bus say at which
# SIMULATION time their first frame went out: tether-canutil prints
#   "tether-canutil CMD: first frame sent at sim_t=T s"  and a summary ending in
#   "; first frame at sim_t=T s"
# with T the newest valid SensorTime (0x112) it received before that frame.
#
# Each case starts the injector first, waits until it has joined the bus (its socket file is in
# the bus folder), then starts a sender that repeats, every 1 ms, the sample stream
#   SensorTime 1234.567 s, SensorTime 1000.000 s (older), SensorTime 9999.999 s with a corrupt
#   CRC, SensorAngle (0x110, what spoof captures)
# so the injector has seen the whole stream from its first frame: the only right answer is
# 1234.567 (an older sample must not move the time back, a bad CRC must not count).
# Each script's one JSON line (scripts/lib/fault-common.sh) carries the same time as sim_time_s.
# Usage: fault_injectors_sim_time.sh REPO_ROOT WORK_DIR   (TETHER_BIN_DIR: the build folder)
set -uo pipefail
ROOT=$1
work=$2
rm -rf "$work" && mkdir -p "$work"
export TETHER_BUS_DIR=$work/bus
S=$ROOT/scripts
source "$S/lib/fault-common.sh"; trap - EXIT INT TERM
CU=$(fault_bin tether-canutil) || exit 1

# Frames encoded with the codec (SensorTime{sample_counter, sim_time_s}, SensorAngle{5, 0.5 rad});
# tests/can/gw/sim_clock_test.cpp covers the decoding itself.
T1234=112#00330070682D0100     # SensorTime, sim_time_s 1234.567
T1000=112#6522000024F40000     # SensorTime, sim_time_s 1000.000
BAD9999=112#3B4400F067890900   # SensorTime, sim_time_s 9999.999, CRC byte corrupted
ANGLE=110#6E050500404B4C00     # SensorAngle

fail=0
check() { if eval "$2"; then echo "ok: $1"; else echo "FAIL: $1"; fail=1; fi; }
pids=()
cleanup() { local p; for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null; wait "$p" 2>/dev/null; done; pids=(); }
trap cleanup EXIT

# wait_member BUS: until a member socket is in the bus folder (at most 10 s).
wait_member() {
  local i
  for i in $(seq 500); do
    compgen -G "$TETHER_BUS_DIR/$1/*.sock" >/dev/null && return 0
    sleep 0.02
  done
  echo "FAIL: nobody joined unix:$1 within 10 s"; fail=1; return 1
}
# start_sender BUS FRAME...: the sample stream at 1 kHz until cleanup.
start_sender() {
  local bus=$1; shift
  "$CU" send "unix:$bus" "$@" --count 100000 --gap-ms 1 >"$work/sender-$bus.log" 2>&1 &
  pids+=($!)
}
# line_of FILE TEXT: the number of the first line holding TEXT (empty if none).
line_of() { grep -nF -- "$2" "$1" | head -1 | cut -d: -f1; }
# json_line_says LOG FAULT TIME: the log (stdout and stderr) has exactly one JSON line of the
# script (scripts/lib/fault-common.sh: it starts with "fault"; the tool's own JSON line, which
# the script passes to stderr, starts with "injector"), for FAULT at sim_time_s TIME (a number,
# or null).
json_line_says() {
  [[ $(grep -c '^{"fault"' "$1") == 1 ]] || return 1
  grep '^{"fault"' "$1" | /usr/bin/python3 -c '
import json, sys
rec = json.loads(sys.stdin.read())
want = None if sys.argv[2] == "null" else float(sys.argv[2])
sys.exit(0 if rec["fault"] == sys.argv[1] and rec["sim_time_s"] == want
         and rec["time_source"] == (None if want is None else "first_frame") else 1)' "$2" "$3"
}

# --- spoof: first forged frame at the newest valid SensorTime --------------------------------
"$S/fault-spoof.sh" --bus unix:sp --id 110 --count 2 >"$work/spoof.log" 2>&1 &
sp=$!
wait_member sp && start_sender sp "$T1234" "$T1000" "$BAD9999" "$ANGLE"
wait "$sp"; rc=$?
cleanup
cat "$work/spoof.log"
check "spoof exits 0" '[[ $rc == 0 ]]'
check "spoof prints the first frame's sim time as soon as it is sent" \
  'grep -qxF "tether-canutil spoof: first frame sent at sim_t=1234.567 s" "$work/spoof.log"'
check "spoof summary keeps its message and ends in the first frame's sim time" \
  'grep -qE "^tether-canutil spoof: unix:sp: 2 forged frame\(s\) of 0x110 \(counter \+8, CRC over data ID 0xE110, the frame.s own\); first frame at sim_t=1234\.567 s$" "$work/spoof.log"'
a=$(line_of "$work/spoof.log" "first frame sent at"); b=$(line_of "$work/spoof.log" "forged frame(s)")
check "spoof: the first-frame line comes before the summary" '[[ -n $a && -n $b && $a -lt $b ]]'
check "spoof prints one JSON line with the first frame's sim time" 'json_line_says "$work/spoof.log" spoof 1234.567'

# --- flood: synchronised on the first SensorTime, then floods -------------------------------
"$S/fault-flood.sh" --bus unix:fl --id 000 --duration-s 0.5 --sim-sync-s 5 >"$work/flood.log" 2>&1 &
fp=$!
wait_member fl && start_sender fl "$T1234" "$T1000" "$BAD9999" "$ANGLE"
wait "$fp"; rc=$?
cleanup
cat "$work/flood.log"
check "flood script exits 0" '[[ $rc == 0 ]]'
check "flood prints the first frame's sim time" \
  'grep -qxF "tether-canutil flood: first frame sent at sim_t=1234.567 s" "$work/flood.log"'
check "flood summary keeps its message and ends in the first frame's sim time" \
  'grep -qE "^tether-canutil flood: unix:fl: id 0x0, [0-9]+ frames in [0-9.]+ s \([0-9]+/s\), [0-9]+ not sent \(queue full\), [0-9]+ peer drops; first frame at sim_t=1234\.567 s$" "$work/flood.log"'
check "flood script's own messages still there" 'grep -q "^fault-flood: flooding id 000 on unix:fl" "$work/flood.log"'
check "flood prints one JSON line with the first frame's sim time" 'json_line_says "$work/flood.log" flood 1234.567'

# --- replay of a candump -l log ------------------------------------------------------------
for k in 0 1 2; do printf '(1700000000.%06d) fl 110#6E050500404B4C00\n' "$k"; done >"$work/old.log"
"$S/fault-replay.sh" --bus unix:rp --log "$work/old.log" --wait-s 0 --gap-ms 1 --sim-sync-s 5 >"$work/replay.log" 2>&1 &
rp=$!
wait_member rp && start_sender rp "$T1234" "$T1000" "$BAD9999" "$ANGLE"
wait "$rp"; rc=$?
cleanup
cat "$work/replay.log"
check "replay script exits 0" '[[ $rc == 0 ]]'
check "replay prints the first frame's sim time" \
  'grep -qxF "tether-canutil replay: first frame sent at sim_t=1234.567 s" "$work/replay.log"'
check "replay summary keeps its message and ends in the first frame's sim time" \
  'grep -qxF "tether-canutil replay: unix:rp: 3 frames of $work/old.log sent, 0 failed; first frame at sim_t=1234.567 s" "$work/replay.log"'
check "replay script's own message still there" 'grep -qxF "fault-replay: replayed old frames on unix:rp" "$work/replay.log"'
check "replay prints one JSON line with the first frame's sim time" 'json_line_says "$work/replay.log" replay 1234.567'

# --- no valid SensorTime on the bus: unknown, and the fault still goes out -------------------
start_sender un "$BAD9999" "$ANGLE"
wait_member un
"$S/fault-flood.sh" --bus unix:un --duration-s 0.6 --sim-sync-s 0.3 >"$work/unknown.log" 2>&1; rc=$?
cleanup
cat "$work/unknown.log"
check "flood without a valid SensorTime exits 0" '[[ $rc == 0 ]]'
check "flood without a valid SensorTime says sim_t=unknown" \
  'grep -qxF "tether-canutil flood: first frame sent at sim_t=unknown" "$work/unknown.log" &&
   grep -qE "peer drops; first frame at sim_t=unknown$" "$work/unknown.log"'
check "flood without a valid SensorTime: its JSON line says sim_time_s null" 'json_line_says "$work/unknown.log" flood null'

# --- bad input still one line and exit 2 ----------------------------------------------------
for cmd in "fault-flood.sh --bus unix:x --sim-sync-s abc" "fault-spoof.sh --bus unix:x --id 110 --sim-sync-s -1" \
           "fault-replay.sh --bus unix:x --sim-sync-s x"; do
  err=$("$S"/$cmd 2>&1 >/dev/null); rc=$?
  check "bad args exit 2 with one line: $cmd" '[[ $rc == 2 && $(printf "%s\n" "$err" | wc -l) == 1 ]]'
done
for args in "flood unix:x --id 0 --sim-sync-s -1" "spoof unix:x --id 110 --sim-sync-s nan" \
            "replay unix:x $work/old.log --sim-sync-s 1e9"; do
  err=$("$CU" $args 2>&1 >/dev/null); rc=$?
  check "tether-canutil $args: exit 2 with one line" '[[ $rc == 2 && $(printf "%s\n" "$err" | wc -l) == 1 ]]'
done

rm -rf "$work"
exit $fail
