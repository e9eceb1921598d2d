#!/usr/bin/env bash
# Rig speed, each number beside a baseline measured in the same run, then the comparison table:
#  1. lockstep steps per second over the unix bus for the paper's 25-hour maneuver at 1 s steps
#     (90,000 steps), without and with the CSV + bus-log recording, with --rt and pinned
#     (tether-fw --cpu A, tether-plant --cpu B), beside the raw ping-pong round-trip rate of the
#     same transport (rig_bus_pingpong) placed and set up the same way: sender on A, echo on B,
#     each with the rig's --rt recipe (SCHED_FIFO 80 / 70, mlockall, /dev/cpu_dma_latency 0:
#     rig_bus_pingpong RT_A RT_B); and unpinned SCHED_OTHER beside the unpinned ping-pong.
#     Also printed, not compared: the pinned ping-pong under chrt -f alone (FIFO without the PM
#     QoS request), the baseline before: its idle CPUs halt, and in a VM every cross-CPU wake-up
#     of a halted vCPU is an IPI exit, so it ran at a fifth of the rig that holds the request.
#     Goal: >= 0.65x the ping-pong rate (a step costs about one round trip).
#     Beside the rates (load-insensitive, to tell the rig's work from the machine's wake-ups):
#     CPU time per step of each process and per round trip of the ping-pong (/usr/bin/time), and
#     the machine's wake-up IPIs (/proc/interrupts RES + CAL: rescheduling and function-call
#     interrupts; a remote wake-up of an idle CPU is queued on it with the latter) per step and
#     per round trip.
#  2. tether-fw loop wake-up latency (jitter: p50, p99, max), execution and send time, slips, in
#     real time at 100 Hz and 1 kHz (controller.period_s 1 s at --time-scale 100 / 1000, the
#     plant running beside it), beside cyclictest (Debian rt-tests) at the same period,
#     SCHED_OTHER unpinned, and with --rt / -p 80 pinned to the same CPU (the plant then --rt at
#     70 on CPU B, below the controller). SCHED_OTHER blocks: tether-fw's loop thread asks for a
#     short EEVDF slice (tether-fw --slice-us, default 100 us: its wake-up preempts a CPU-bound
#     task instead of waiting up to a scheduler tick; common/realtime.hpp step 5), and cyclictest
#     runs the same way (rig_slice_exec SLICE_US cyclictest ..., the slice inherited by its
#     threads), the baseline and the stall detector alike; unpinned (a pinned SCHED_OTHER thread
#     cannot flee a busy CPU: measured worse under load, README). Goal: p99 within 1.5x of cyclictest's, 0 slips
#     (medians over the rounds). Late wake-ups are counted alike for both: wake-ups >= 1 period
#     late (cyclictest's histogram at and above the interval; tether-fw's late_wakeups), while
#     tether-fw's slips count missed deadlines (one wake-up 4 periods late = 4 slips). A stall
#     detector runs BESIDE tether-fw in its block: rig_stall_detector (bench/rig/stall_detector.cpp,
#     cyclictest's loop that also keeps the CLOCK_MONOTONIC time of each late wake-up) at the
#     same period, in FIFO blocks at priority 79 on tether-fw's CPU (below it, above the plant),
#     in SCHED_OTHER blocks one pinned on each CPU (tether-fw is unpinned there) with the fw's
#     slice and no PM QoS request (cyclictest --laptop); its late wake-ups in the same seconds say whether the fw's late wake-ups are the
#     machine's, block by block and event by event (a late wake-up of tether-fw, from its deadline
#     to its wake-up, that overlaps one of the detector's: both were held at once). Beside every jitter
#     block also the machine's steal time in it (/proc/stat, all CPUs, ms: time the hypervisor
#     ran something else on our vCPUs; a timer cannot fire on a vCPU that is not running).
#     FIFO blocks run the rig's --rt recipe, which includes tether-fw's hybrid wake-up where the
#     period allows it (tether-fw --spin-us; default controller.rt_spin_us = 500 us when the
#     period is >= 10x it: at 100 Hz, not at 1 kHz; firmware/rate_loop.hpp): the loop sleeps to
#     deadline - spin and polls the clock to the deadline, absorbing a halted vCPU's slow
#     wake-up; cyclictest does not spin. At 100 Hz the old FIFO block (--spin-us 0) runs too,
#     beside the same cyclictest, so both print; the spin's CPU per second is printed with it.
#     Slips are attributed per block: the machine's when the stall detector beside tether-fw was
#     late too in that block, else the rig's (a clean block: the rig could have avoided them);
#     and tether-fw's late wake-ups event by event (above; "-": a side logged fewer than it had).
#     A row with any slip in any round is NOT met (0 slips is the goal), with that split beside it.
# Blocks are interleaved (baseline, rig, baseline, rig) so that both see the same machine load;
# the 1-minute load average is sampled before every block and printed beside every figure (a
# shared machine's numbers mean little without it). Ends with the README's table in one go and
# the script's run time (4-6 minutes with the defaults).
#
#   scripts/bench-rig.sh [--build-dir DIR] [--rounds N] [--jitter-s S] [--cpus A,B]
#                        [--lockstep-cpus A,B] [--slice-us US] [--json]
#     --rounds N   rounds (default 3; medians need >= 3)    --jitter-s S  seconds per jitter block (5)
#     --cpus A,B   FIFO jitter blocks: CPU of tether-fw (and cyclictest), of tether-plant (0,0: one
#                  CPU, the controller at 80 above the plant at 70; measured better in a VM, where
#                  waking a task on another vCPU costs an IPI exit and now and then milliseconds)
#     --lockstep-cpus A,B  lockstep: CPU of tether-fw, of tether-plant (default 0,1; 0,0 on 1 CPU)
#     --slice-us US  SCHED_OTHER jitter blocks: the slice of tether-fw's loop thread and of
#                  cyclictest (default 100; 0: the kernel's default for both, the old blocks)
#     --same-as DIR  no benchmark: the recorded 90,000-step lockstep run (CSV + bus log) with the
#                  binaries of build folder DIR (e.g. main's) and with this build's; the plant CSVs
#                  must be byte-identical and the controller CSVs identical but for their wall-clock
#                  exec_us column (exit 0, else 1 with the first difference; a few seconds)
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=build ROUNDS=3 JITTER_S=5 JSON=0 CPUS=0,0 LCPUS="" SAME_AS="" SLICE_US=100
while [[ $# -gt 0 ]]; do
  case $1 in
    --build-dir) BUILD_DIR=$2; shift 2 ;;
    --rounds) ROUNDS=$2; shift 2 ;;
    --jitter-s) JITTER_S=$2; shift 2 ;;
    --cpus) CPUS=$2; shift 2 ;;
    --lockstep-cpus) LCPUS=$2; shift 2 ;;
    --slice-us) SLICE_US=$2; shift 2 ;;
    --json) JSON=1; shift ;;
    --same-as) SAME_AS=$2; shift 2 ;;
    -h|--help) sed -n '2,67p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "bench-rig: error: unknown option '$1'" >&2; exit 2 ;;
  esac
done
[[ $ROUNDS =~ ^[1-9][0-9]*$ ]] || { echo "bench-rig: error: --rounds must be a positive integer" >&2; exit 2; }
(( ROUNDS >= 3 )) || { echo "bench-rig: error: --rounds must be >= 3 (the table gives medians)" >&2; exit 2; }
[[ $JITTER_S =~ ^[1-9][0-9]*$ ]] || { echo "bench-rig: error: --jitter-s must be a positive integer" >&2; exit 2; }
[[ $SLICE_US =~ ^(0|[1-9][0-9]{0,5})$ ]] && (( SLICE_US == 0 || (SLICE_US >= 100 && SLICE_US <= 100000) )) ||
  { echo "bench-rig: error: --slice-us must be 0 or 100..100000" >&2; exit 2; }
if [[ -z $LCPUS ]]; then
  if [[ $(nproc) -ge 2 ]]; then LCPUS=0,1; else LCPUS=0,0; fi
fi
[[ $CPUS =~ ^([0-9]+),([0-9]+)$ ]] || { echo "bench-rig: error: --cpus must be A,B (two CPU numbers)" >&2; exit 2; }
CPU_FW=${BASH_REMATCH[1]} CPU_PLANT=${BASH_REMATCH[2]}
[[ $LCPUS =~ ^([0-9]+),([0-9]+)$ ]] || { echo "bench-rig: error: --lockstep-cpus must be A,B (two CPU numbers)" >&2; exit 2; }
LCPU_FW=${BASH_REMATCH[1]} LCPU_PLANT=${BASH_REMATCH[2]}
[[ -d $BUILD_DIR ]] || { echo "bench-rig: error: --build-dir $BUILD_DIR: not a folder (configure with -DTETHER_BENCH=ON and build tether-plant tether-fw rig_bus_pingpong there)" >&2; exit 1; }
# The path of executable $1 under BUILD_DIR (default $BUILD_DIR), or nothing (never fails: the
# caller says what is missing).
find_bin() { find "${2:-$BUILD_DIR}" -maxdepth 3 -type f -name "$1" -perm -u+x 2>/dev/null | head -1 || true; }
PLANT=$(find_bin tether-plant) FW=$(find_bin tether-fw) PP=$(find_bin rig_bus_pingpong) SLX=$(find_bin rig_slice_exec)
SD=$(find_bin rig_stall_detector)
ALLOWED_CPUS=$(python3 -c 'import os; print(*sorted(os.sched_getaffinity(0)))')  # the SCHED_OTHER detectors' CPUs
NEED="tether-plant:PLANT tether-fw:FW rig_bus_pingpong:PP rig_slice_exec:SLX rig_stall_detector:SD"
[[ -n $SAME_AS ]] && NEED="tether-plant:PLANT tether-fw:FW"  # --same-as runs no ping-pong
MISSING=""
for b in $NEED; do v=${b#*:}; [[ -n ${!v} ]] || MISSING+=" ${b%%:*}"; done
[[ -z $MISSING ]] || { echo "bench-rig: error: not built in $BUILD_DIR:$MISSING (cmake -DTETHER_BENCH=ON, then cmake --build $BUILD_DIR --target tether-plant tether-fw rig_bus_pingpong rig_slice_exec rig_stall_detector)" >&2; exit 1; }
if [[ -n $SAME_AS ]]; then
  [[ -d $SAME_AS ]] || { echo "bench-rig: error: --same-as $SAME_AS: not a folder" >&2; exit 2; }
  OPLANT=$(find_bin tether-plant "$SAME_AS") OFW=$(find_bin tether-fw "$SAME_AS")
  [[ -n $OPLANT && -n $OFW ]] || { echo "bench-rig: error: --same-as $SAME_AS: no tether-plant / tether-fw there" >&2; exit 2; }
  TMP=$(mktemp -d /tmp/bench-rig.XXXXXX)
  trap 'rm -rf "$TMP"' EXIT
  same_run() {  # $1 = tag, $2 = plant, $3 = fw
    local bus=unix:same-$$-$1
    "$2" --bus "$bus" --lockstep --from -82.82 --duration-s 90000 --csv "$TMP/$1-plant.csv" \
      --bus-log "$TMP/$1-bus.log" --log-level warn >/dev/null 2>"$TMP/$1-plant.err" &
    local pp=$!
    sleep 0.1
    "$3" --bus "$bus" --lockstep --target -14.08 --wn 1.7e-4 --zeta 1 --mode maneuver --duration-s 90000 \
      --csv "$TMP/$1-fw.csv" --log-level warn >/dev/null 2>"$TMP/$1-fw.err" || { echo "bench-rig: error: $3 failed: $(tail -1 "$TMP/$1-fw.err")" >&2; exit 1; }
    wait "$pp" || { echo "bench-rig: error: $2 failed: $(tail -1 "$TMP/$1-plant.err")" >&2; exit 1; }
  }
  same_run other "$OPLANT" "$OFW"
  same_run this "$PLANT" "$FW"
  python3 - "$TMP" <<'PY'
import csv, sys
t = sys.argv[1]
a, b = open(f"{t}/other-plant.csv", "rb").read(), open(f"{t}/this-plant.csv", "rb").read()
rows = a.count(b"\n") - 1
if a != b:
    la, lb = a.split(b"\n"), b.split(b"\n")
    i = next((k for k in range(min(len(la), len(lb))) if la[k] != lb[k]), min(len(la), len(lb)))
    print(f"bench-rig: plant CSV differs at line {i + 1}"); sys.exit(1)
def fw(p):
    r = list(csv.reader(open(p)))
    drop = r[0].index("exec_us") if "exec_us" in r[0] else -1
    return [[c for k, c in enumerate(x) if k != drop] for x in r]
fa, fb = fw(f"{t}/other-fw.csv"), fw(f"{t}/this-fw.csv")
if fa != fb:
    i = next((k for k in range(min(len(fa), len(fb))) if fa[k] != fb[k]), min(len(fa), len(fb)))
    print(f"bench-rig: controller CSV differs at line {i + 1} (exec_us ignored)"); sys.exit(1)
if rows != 90001:
    print(f"bench-rig: the plant CSV has {rows} rows, not 90001"); sys.exit(1)
print(f"bench-rig: same results: plant CSV byte-identical ({rows} rows), controller CSV identical but for exec_us ({len(fa) - 1} rows)")
PY
  exit $?
fi
CYCLICTEST=$(command -v cyclictest || true)
[[ -n $CYCLICTEST ]] || { echo "bench-rig: error: cyclictest not found (apt-get install rt-tests; scripts/setup.sh does)" >&2; exit 1; }
TMP=$(mktemp -d /tmp/bench-rig.XXXXXX)
# Background processes still running, one PID a line in $TMP/pids: the blocks run in $(...) and
# <(...) subshells, whose variables never reach this shell, so the list is a file that every
# subshell appends to (track) and takes its PIDs off once it has waited for them (untrack); the
# EXIT trap stops what is left (an error or a signal in the middle of a block). A PID may be
# /usr/bin/time's: its child (the program it measures) is stopped first.
: >"$TMP/pids"
track() { echo "$1" >>"$TMP/pids"; }
untrack() { local p; for p in "$@"; do sed -i "/^$p\$/d" "$TMP/pids"; done; }
# Runs "$@" in the background with stdout to file $1 (tracked while it runs); returns its status.
tracked() {
  local out=$1 pid rc=0
  shift
  "$@" >"$out" &
  pid=$!; track "$pid"
  wait "$pid" || rc=$?
  untrack "$pid"
  return "$rc"
}
cleanup() {
  local p
  if [[ -f $TMP/pids ]]; then
    while read -r p; do pkill -TERM -P "$p" 2>/dev/null || true; kill -TERM "$p" 2>/dev/null || true; done <"$TMP/pids"
  fi
  rm -rf "$TMP"
}
trap cleanup EXIT
LOAD_START=$(cut -d' ' -f1-3 /proc/loadavg)
load1() { cut -d' ' -f1 /proc/loadavg; }
declare -A LOADS  # figure -> the 1-minute load averages sampled before its blocks

# ---- 1. lockstep throughput ------------------------------------------------------------
# The rig as a real-time rig runs it: --rt (tether-fw SCHED_FIFO 80, tether-plant 70), tether-fw
# pinned to --lockstep-cpus A and tether-plant to B; its baseline the ping-pong pinned the same way
# with the same --rt recipe (rig_bus_pingpong ... A B 80 70: FIFO, mlockall, cpu_dma_latency 0).
# Also, as before, both unpinned under SCHED_OTHER beside the unpinned ping-pong (under load a
# pinned SCHED_OTHER process cannot flee a busy CPU: not a rig setting).
# CPU time (user + system, /usr/bin/time: 10 ms resolution) per step of each process, and per
# ping-pong round trip of both: the rig's own work, which the load hardly changes, beside rates
# that move with the load and with how fast the machine wakes a sleeping CPU.
TIMECMD=(/usr/bin/time -f '%U %S')
[[ -x /usr/bin/time ]] || TIMECMD=()
# Wake-up IPIs of the whole machine (/proc/interrupts RES + CAL, all CPUs): a wake-up of a task on
# another CPU that is not polling in idle is one. Per step / round trip: the cross-CPU wake-ups
# (on a loaded machine others' add to it).
res_ipis() { awk '$1 == "RES:" || $1 == "CAL:" {for (i = 2; i <= NF; i++) if ($i ~ /^[0-9]+$/) s += $i; n++} END{if (n) print s}' /proc/interrupts 2>/dev/null || true; }
# The machine's steal time so far, ms (/proc/stat "cpu" line, 8th value, USER_HZ ticks; all CPUs).
steal_ms() { awk -v hz="$(getconf CLK_TCK)" '$1 == "cpu" {printf "%d", $9 * 1000 / hz}' /proc/stat; }
per() { [[ -n $1 && -n $2 ]] && awk -v a="$1" -v b="$2" -v n="$3" 'BEGIN{printf "%.2f", (b - a) / n}' || echo -; }
cpu_us() {  # $1 = /usr/bin/time output file, $2 = count; prints us per count (or -)
  [[ -s $1 ]] || { echo -; return; }
  tail -1 "$1" | awk -v n="$2" '{printf "%.1f", ($1 + $2) * 1e6 / n}'
}
lockstep_run() {  # $1 = tag, $2 = record (0/1), $3 = rt+pinned (0/1); prints "steps/s steps wall final fw_cpu_us plant_cpu_us res_ipis_per_step"
  local bus=unix:bench-$$-$1 rec=() frec=() prt=() frt=()
  [[ $2 == 1 ]] && rec=(--csv "$TMP/$1-plant.csv" --bus-log "$TMP/$1-bus.log") && frec=(--csv "$TMP/$1-fw.csv")
  [[ $3 == 1 ]] && prt=(--rt --rt-priority 70 --cpu "$LCPU_PLANT") && frt=(--rt --rt-priority 80 --cpu "$LCPU_FW")
  local tp=() tf=() res0
  res0=$(res_ipis)
  [[ ${#TIMECMD[@]} -gt 0 ]] && tp=("${TIMECMD[@]}" -o "$TMP/$1-plant.time") && tf=("${TIMECMD[@]}" -o "$TMP/$1-fw.time")
  "${tp[@]}" "$PLANT" --bus "$bus" --lockstep --from -82.82 --duration-s 90000 --json-summary "$TMP/$1-plant.json" \
    --log-level warn "${prt[@]}" "${rec[@]}" >/dev/null 2>"$TMP/$1-plant.err" &
  local pp=$!; track "$pp"
  sleep 0.1
  local frc=0
  tracked /dev/null "${tf[@]}" "$FW" --bus "$bus" --lockstep --target -14.08 --wn 1.7e-4 --zeta 1 --mode maneuver --duration-s 90000 \
    --json-summary "$TMP/$1-fw.json" --log-level warn "${frt[@]}" "${frec[@]}" 2>"$TMP/$1-fw.err" || frc=$?
  if (( frc != 0 )); then  # the caller reports the missing steps
    echo "bench-rig: error: tether-fw failed (exit $frc): $(tail -1 "$TMP/$1-fw.err")" >&2
    pkill -TERM -P "$pp" 2>/dev/null || true; kill -TERM "$pp" 2>/dev/null || true
  fi
  wait "$pp" || true
  untrack "$pp"
  (( frc == 0 )) || return 0
  if [[ $3 == 1 ]] && grep -q -- '--rt:' "$TMP/$1-fw.err" "$TMP/$1-plant.err"; then
    echo "bench-rig: warning: --rt not fully permitted: $(grep -h -- '--rt:' "$TMP/$1-fw.err" | head -1)" >&2
  fi
  python3 -c '
import json, sys
d = json.load(open(sys.argv[1]))
print("%.0f %d %.3f %.4f" % (d["steps"] / d["wall_s"], d["steps"], d["wall_s"], d["final_theta_deg"]), end=" ")' "$TMP/$1-plant.json"
  echo "$(cpu_us "$TMP/$1-fw.time" 90000) $(cpu_us "$TMP/$1-plant.time" 90000) $(per "$res0" "$(res_ipis)" 90000)"
}
pp_run() {  # $1 = tag, $2 = rounds, $3.. = rig_bus_pingpong's CPU arguments; prints "round_trips/s cpu_us_per_round_trip res_ipis_per_round_trip"
  local t=() res0
  res0=$(res_ipis)
  [[ ${#TIMECMD[@]} -gt 0 ]] && t=("${TIMECMD[@]}" -o "$TMP/$1-pp.time")
  local rate
  tracked "$TMP/$1-pp.json" "${t[@]}" "$PP" "unix:$1-$$" "$2" "${@:3}" 2>"$TMP/$1-pp.err" || true
  rate=$(pp_rate <"$TMP/$1-pp.json")
  if grep -q -- '--rt:' "$TMP/$1-pp.err"; then echo "bench-rig: warning: ping-pong $(grep -h -- '--rt:' "$TMP/$1-pp.err" | head -1)" >&2; fi
  echo "$rate $(cpu_us "$TMP/$1-pp.time" "$2") $(per "$res0" "$(res_ipis)" "$2")"
}
pp_rate() { python3 -c 'import json,sys; print(round(json.load(sys.stdin)["round_trips_per_s"]))'; }
PP_FIFO=(chrt -f 75)
chrt -f 75 true 2>/dev/null || { PP_FIFO=(); echo "bench-rig: warning: chrt -f not permitted: the chrt-only ping-pong runs SCHED_OTHER" >&2; }
pp_rates=() ppc_rates=() ls_rates=() lsrec_rates=() ppu_rates=() lsu_rates=()
pp_cpu=() ppu_cpu=() ls_fcpu=() ls_pcpu=() lsu_fcpu=() lsu_pcpu=() pp_ipi=() ppu_ipi=() ls_ipi=() lsu_ipi=()
for r in $(seq "$ROUNDS"); do
  LOADS[ls]+="$(load1) "
  read -r rate cpu ipi < <(pp_run "pp$r" 50000 "$LCPU_FW" "$LCPU_PLANT" 80 70)
  pp_rates+=("$rate"); pp_cpu+=("$cpu"); pp_ipi+=("$ipi")
  tracked "$TMP/ppc$r.json" "${PP_FIFO[@]}" "$PP" "unix:ppc-$$-$r" 20000 "$LCPU_FW" "$LCPU_PLANT" || true
  ppc_rates+=("$(pp_rate <"$TMP/ppc$r.json")")
  read -r rate steps wall final fcpu pcpu ipi < <(lockstep_run "ls$r" 0 1)
  [[ $steps == 90000 ]] || { echo "bench-rig: error: lockstep run made $steps steps, not 90000" >&2; exit 1; }
  ls_rates+=("$rate"); ls_fcpu+=("$fcpu"); ls_pcpu+=("$pcpu"); ls_ipi+=("$ipi")
  read -r rate steps wall final fcpu pcpu ipi < <(lockstep_run "lsrec$r" 1 1)
  [[ $steps == 90000 ]] || { echo "bench-rig: error: recording lockstep run made $steps steps, not 90000" >&2; exit 1; }
  lsrec_rates+=("$rate")
  LOADS[lsu]+="$(load1) "
  read -r rate cpu ipi < <(pp_run "ppu$r" 50000)
  ppu_rates+=("$rate"); ppu_cpu+=("$cpu"); ppu_ipi+=("$ipi")
  read -r rate steps wall final fcpu pcpu ipi < <(lockstep_run "lsu$r" 0 0)
  [[ $steps == 90000 ]] || { echo "bench-rig: error: unpinned lockstep run made $steps steps, not 90000" >&2; exit 1; }
  lsu_rates+=("$rate"); lsu_fcpu+=("$fcpu"); lsu_pcpu+=("$pcpu"); lsu_ipi+=("$ipi")
done

# ---- 2. wake-up jitter -----------------------------------------------------------------
# SCHED_OTHER blocks unpinned (tether-fw, tether-plant and cyclictest alike: a pinned SCHED_OTHER
# thread cannot flee a busy CPU), tether-fw --slice-us SLICE_US and cyclictest under
# rig_slice_exec SLICE_US (SLICED=1 cyclic ...); FIFO blocks pinned: cyclictest -a A, tether-fw
# --cpu A, tether-plant --cpu B (--rt 70).
cyclic() {  # $1 = interval us, $2 = loops, $3.. extra; prints "p50 p99 max late steal_ms" in us (late: wake-ups >= 1 period late)
  local out=$TMP/cyclic.$BASHPID pre=() st0
  [[ ${SLICED:-0} == 1 ]] && pre=("$SLX" "$SLICE_US")
  st0=$(steal_ms)
  tracked "$out" "${pre[@]}" "$CYCLICTEST" -m -q -i "$1" -l "$2" -h 20000 "${@:3}" 2>/dev/null || true
  echo "steal $(( $(steal_ms) - st0 ))" >>"$out"
  IV=$1 python3 - "$out" <<'PY'
import sys
hist = []; mx = None; over = 0
for line in open(sys.argv[1]):
    if line.startswith("#") or line.startswith("steal "):
        if "Max Latencies" in line: mx = int(line.split(":")[1].split()[0])
        if "Histogram Overflows" in line: over = int(line.split(":")[1].split()[0])
        continue
    parts = line.split()
    if len(parts) >= 2 and parts[0].isdigit(): hist.append((int(parts[0]), int(parts[1])))
n = sum(c for _, c in hist)
def q(p):
    acc = 0
    for us, c in hist:
        acc += c
        if acc >= p * n: return us
    return None
import os
iv = int(os.environ["IV"])
late = sum(c for us, c in hist if us >= iv) + over
steal = next((l.split()[1] for l in open(sys.argv[1]) if l.startswith("steal ")), "-")
print(q(0.5), q(0.99), mx, late, steal)
PY
}
fw_jitter() {  # $1 = time scale (period 1 s), $2 = tag, $3 = rt (0/1), $4.. = more tether-fw options; prints "p50 p99 max slips exec_p99 send_p99 slips_late_wake slips_overrun late_wakeups beside_late beside_max steal_ms spin_us spins_early spins_late spin_cpu_us_per_s sleep_p99 sleep_max late_in_stalls late_not"
  local bus=unix:jit-$$-$2 prt=() frt=(--slice-us "$SLICE_US") sliced=1 st0
  [[ $3 == 1 ]] && prt=(--rt --rt-priority 70 --cpu "$CPU_PLANT") && frt=(--rt --rt-priority 80 --cpu "$CPU_FW") && sliced=0
  frt+=("${@:4}")
  st0=$(steal_ms)
  "$PLANT" --bus "$bus" --time-scale "$1" --from -82.82 --log-level warn "${prt[@]}" >/dev/null 2>&1 &
  local pp=$!; track "$pp"
  sleep 0.1
  # The stall detector beside the fw, over the fw's seconds (it starts with it, ends 0.1 s before):
  # rig_stall_detector, cyclictest's loop with the times of its late wake-ups (CLOCK_MONOTONIC):
  # FIFO 79 on the fw's CPU in FIFO blocks; in SCHED_OTHER blocks, where tether-fw is unpinned,
  # one on each CPU this script may use, pinned there, SCHED_OTHER with the fw's slice (a stall
  # of whichever CPU tether-fw waited on is seen by that CPU's detector).
  local dets=() d det i=0 side_pids=()
  if [[ $3 == 1 ]]; then dets=("$CPU_FW:79"); else for d in $ALLOWED_CPUS; do dets+=("$d:"); done; fi
  rm -f "$TMP/$2-side".*.json
  for d in "${dets[@]}"; do
    det=("$SD" "$((1000000 / $1))" "$(( (JITTER_S * 10 - 1) * $1 / 10 ))" "${d%%:*}")
    [[ -n ${d#*:} ]] && det+=("${d#*:}")
    [[ $sliced == 1 ]] && det=("$SLX" "$SLICE_US" "${det[@]}")
    "${det[@]}" >"$TMP/$2-side.$i.json" 2>"$TMP/$2-side.$i.err" &
    side_pids+=("$!"); track "$!"; i=$((i + 1))
  done
  tracked /dev/null timeout -s TERM "$JITTER_S" "$FW" --bus "$bus" --time-scale "$1" --target -14.08 --mode maneuver \
    "${frt[@]}" --json-summary "$TMP/$2-fw.json" --log-level warn 2>"$TMP/$2-fw.err" || true
  kill -TERM "$pp" 2>/dev/null || true; wait "$pp" 2>/dev/null || true
  wait "${side_pids[@]}" 2>/dev/null || true
  untrack "$pp" "${side_pids[@]}"
  STEAL=$(( $(steal_ms) - st0 )) python3 -c '
import json, os, sys
d = json.load(open(sys.argv[1]))
try:  # one detector per file (SCHED_OTHER: one per CPU): their late wake-ups together
    sides = [json.load(open(f)) for f in sys.argv[2:]]
    det = {"late": sum(x["late"] for x in sides), "max_us": max(x["max_us"] for x in sides),
           "late_first": [e for x in sides for e in x["late_first"]],
           "complete": all(x["late"] == len(x["late_first"]) for x in sides)} if sides else None
except (OSError, ValueError, KeyError):
    det = None
w = d["wake_latency_us"]
# Event by event: a late wake-up of tether-fw, [deadline, wake-up] on CLOCK_MONOTONIC, belongs to
# the machine when it overlaps a late wake-up of the detector (both held at once), else to the
# rig. "-" when a side has no times (no detector output, or more late wake-ups than were logged).
matched = unmatched = "-"
if det is not None and "loop_start_mono_ns" in d:
    stalls = [(a, a + l) for a, l in det["late_first"]]
    ev = d.get("late_wakeups_first", [])
    if len(ev) == d.get("late_wakeups", 0) and det["complete"]:
        t0 = d["loop_start_mono_ns"]
        m = 0
        for e in ev:
            a = t0 + round(e["t_s"] * 1e9)
            b = a + round(e["late_us"] * 1e3)
            m += any(sa < b and sb > a for sa, sb in stalls)
        matched, unmatched = m, len(ev) - m
print(w["p50"], w["p99"], w["max"], d.get("cycle_slips"), d["exec_us"]["p99"], d["send_us"]["p99"],
      d.get("cycle_slips_late_wake", "-"), d.get("cycle_slips_overrun", "-"), d.get("late_wakeups", "-"),
      det["late"] if det else "-", det["max_us"] if det else "-",
      os.environ["STEAL"], d.get("spin_us", "-"), d.get("spins_early", "-"), d.get("spins_late", "-"),
      d.get("spin_cpu_us_per_s", "-"), d.get("sleep_latency_us", {}).get("p99", "-"),
      d.get("sleep_latency_us", {}).get("max", "-"), matched, unmatched)' \
    "$TMP/$2-fw.json" "$TMP/$2-side".*.json
}
declare -A J
for hz in 100 1000; do
  iv=$((1000000 / hz)) loops=$((JITTER_S * hz))
  for r in $(seq "$ROUNDS"); do
    LOADS[o-$hz]+="$(load1) "
    J[cyc-$hz-$r]=$(SLICED=1 cyclic "$iv" "$loops")
    J[fw-$hz-$r]=$(fw_jitter "$hz" "j$hz-$r" 0)
    LOADS[f-$hz]+="$(load1) "
    J[cycrt-$hz-$r]=$(cyclic "$iv" "$loops" -p 80 -a "$CPU_FW")
    J[fwrt-$hz-$r]=$(fw_jitter "$hz" "jrt$hz-$r" 1)
    # 100 Hz FIFO: the rig's --rt recipe spins (tether-fw's default there, rate_loop.hpp
    # choose_spin_ns); the old block without the spin too, beside the same cyclictest.
    if (( hz == 100 )); then
      LOADS[f0-$hz]+="$(load1) "
      J[fwrt0-$hz-$r]=$(fw_jitter "$hz" "jrt0$hz-$r" 1 --spin-us 0)
    fi
  done
done

# ---- report ----------------------------------------------------------------------------
median() { printf '%s\n' "$@" | sort -g | awk '{a[NR]=$1} END{print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
minmax() { printf '%s\n' "$@" | sort -g | awk 'NR==1{lo=$1} {hi=$1} END{print (lo==hi) ? lo : lo "–" hi}'; }
ratio() { awk -v a="$1" -v b="$2" 'BEGIN{printf "%.2f", (b>0)?a/b:0}'; }
PPM=$(median "${pp_rates[@]}") LSM=$(median "${ls_rates[@]}") LSRM=$(median "${lsrec_rates[@]}")
PPUM=$(median "${ppu_rates[@]}") LSUM=$(median "${lsu_rates[@]}")
LSR=$(ratio "$LSM" "$PPM") LSRR=$(ratio "$LSRM" "$PPM") LSUR=$(ratio "$LSUM" "$PPUM")
echo "bench-rig: $(nproc) CPUs, load average at start $LOAD_START, at end $(cut -d' ' -f1-3 /proc/loadavg);" \
  "$ROUNDS rounds (medians); lockstep: tether-fw on CPU $LCPU_FW, tether-plant on CPU $LCPU_PLANT;" \
  "FIFO jitter: tether-fw / cyclictest on CPU $CPU_FW, tether-plant on CPU $CPU_PLANT"
echo "lockstep, unix bus, 90000 steps (25 h at 1 s); --rt, pinned:"
echo "  raw ping-pong, pinned, --rt recipe  ${PPM} round trips/s   [${pp_rates[*]}]"
echo "  (not compared: chrt -f only, no PM QoS request  $(median "${ppc_rates[@]}") round trips/s   [${ppc_rates[*]}])"
echo "  lockstep, no recording             ${LSM} steps/s  = ${LSR} x ping-pong   [${ls_rates[*]}]"
echo "    CPU per step (us, medians): tether-fw $(median "${ls_fcpu[@]}"), tether-plant $(median "${ls_pcpu[@]}"); ping-pong per round trip, both sides: $(median "${pp_cpu[@]}")"
echo "    wake-up IPIs (machine, RES + CAL) per step $(median "${ls_ipi[@]}") [${ls_ipi[*]}], per ping-pong round trip $(median "${pp_ipi[@]}") [${pp_ipi[*]}]"
echo "  lockstep, CSV + bus log            ${LSRM} steps/s  = ${LSRR} x ping-pong   [${lsrec_rates[*]}]"
echo "lockstep, unpinned, SCHED_OTHER:"
echo "  raw ping-pong, unpinned            ${PPUM} round trips/s   [${ppu_rates[*]}]"
echo "  lockstep, no recording             ${LSUM} steps/s  = ${LSUR} x ping-pong   [${lsu_rates[*]}]"
echo "    CPU per step (us, medians): tether-fw $(median "${lsu_fcpu[@]}"), tether-plant $(median "${lsu_pcpu[@]}"); ping-pong per round trip, both sides: $(median "${ppu_cpu[@]}")"
echo "    wake-up IPIs (machine, RES + CAL) per step $(median "${lsu_ipi[@]}") [${lsu_ipi[*]}], per ping-pong round trip $(median "${ppu_ipi[@]}") [${ppu_ipi[*]}]"
echo "wake-up latency, us (p50 / p99 / max), per round; 'late': wake-ups >= 1 period late, the same count for cyclictest and tether-fw;"
echo "  tether-fw's slips = missed deadlines (of them: passed before the wake-up / while the cycle ran, rate_loop.hpp SlipSplit),"
echo "  exec p99 and send p99, us; 'beside': the stall detector (rig_stall_detector) in tether-fw's block, its late wake-ups and max;"
echo "  'during a detector stall': tether-fw's late wake-ups whose [deadline, wake-up] overlaps one of the detector's (CLOCK_MONOTONIC):"
declare -A RAT SLIP CLATE C99 F99 SLW SLO FLATE BLATE STEAL CSTEAL SMACH SRIG SPIN SPC INS NOTS
# A block's slips are the machine's when the stall detector beside tether-fw in the same block
# was late too (a wake-up >= 1 period late), else the rig's (a clean block: the rig could have
# avoided them; a block without a detector figure counts as the rig's).
attrib() {  # $1 = slips, $2 = detector's late wake-ups; prints "machine rig"
  awk -v s="$1" -v b="$2" 'BEGIN{s += 0; if (b ~ /^[0-9]+$/ && b > 0) print s, 0; else print 0, s}'
}
for hz in 100 1000; do
  for r in $(seq "$ROUNDS"); do
    if [[ -n ${J[fwrt0-$hz-$r]:-} ]]; then
      read -r c50 c99 cmx clate cst <<<"${J[cycrt-$hz-$r]}"
      read -r g50 g99 gmx gsl gex gse gsw gso gla bgla bgmx gst _ _ _ _ _ _ gim gin <<<"${J[fwrt0-$hz-$r]}"
      INS[f0-$hz]+="$gim "; NOTS[f0-$hz]+="$gin "
      read -r gm gr <<<"$(attrib "$gsl" "$bgla")"
      SMACH[f0-$hz]+="$gm "; SRIG[f0-$hz]+="$gr "; STEAL[f0-$hz]+="$gst "; CSTEAL[f0-$hz]+="$cst "
      SLW[f0-$hz]+="$gsw "; SLO[f0-$hz]+="$gso "; FLATE[f0-$hz]+="$gla "; BLATE[f0-$hz]+="$bgla "
      RAT[f0-$hz]+="$(ratio "$g99" "$c99") "; SLIP[f0-$hz]+="$gsl "; CLATE[f0-$hz]+="$clate "; C99[f0-$hz]+="$c99 "; F99[f0-$hz]+="$g99 "
      SPIN[f0-$hz]="0"
    fi
    read -r c50 c99 cmx clate cst <<<"${J[cyc-$hz-$r]}"
    read -r cr50 cr99 crmx crlate crst <<<"${J[cycrt-$hz-$r]}"; read -r fr50 fr99 frmx frsl frex frse frsw frso frla brla brmx frst frsp frse_ frsl_ frsc frsq frsm frim frin <<<"${J[fwrt-$hz-$r]}"
    frsp=${frsp%.0}  # "500.0" -> "500"
    read -r f50 f99 fmx fsl fex fse fsw fso fla bla bmx fst _ _ _ _ _ _ fim fin <<<"${J[fw-$hz-$r]}"
    INS[o-$hz]+="$fim "; NOTS[o-$hz]+="$fin "; INS[f-$hz]+="$frim "; NOTS[f-$hz]+="$frin "
    read -r om orr <<<"$(attrib "$fsl" "$bla")"; read -r fm frr <<<"$(attrib "$frsl" "$brla")"
    SMACH[o-$hz]+="$om "; SRIG[o-$hz]+="$orr "; SMACH[f-$hz]+="$fm "; SRIG[f-$hz]+="$frr "; SPIN[f-$hz]="$frsp"; SPC[f-$hz]+="$frsc "
    STEAL[o-$hz]+="$fst "; STEAL[f-$hz]+="$frst "; CSTEAL[o-$hz]+="$cst "; CSTEAL[f-$hz]+="$crst "
    SLW[o-$hz]+="$fsw "; SLO[o-$hz]+="$fso "; SLW[f-$hz]+="$frsw "; SLO[f-$hz]+="$frso "
    FLATE[o-$hz]+="$fla "; BLATE[o-$hz]+="$bla "; FLATE[f-$hz]+="$frla "; BLATE[f-$hz]+="$brla "
    RAT[o-$hz]+="$(ratio "$f99" "$c99") "; SLIP[o-$hz]+="$fsl "; CLATE[o-$hz]+="$clate "; C99[o-$hz]+="$c99 "; F99[o-$hz]+="$f99 "
    RAT[f-$hz]+="$(ratio "$fr99" "$cr99") "; SLIP[f-$hz]+="$frsl "; CLATE[f-$hz]+="$crlate "; C99[f-$hz]+="$cr99 "; F99[f-$hz]+="$fr99 "
    printf '  %4d Hz r%d  SCHED_OTHER: cyclictest %s / %s / %s (late %s; steal %s ms)   tether-fw %s / %s / %s (late %s, of them during a detector stall %s, not %s; slips %s = %s late wake + %s overrun, exec %s, send %s; beside: late %s, max %s; steal %s ms)   p99 ratio %s\n' \
      "$hz" "$r" "$c50" "$c99" "$cmx" "$clate" "$cst" "$f50" "$f99" "$fmx" "$fla" "$fim" "$fin" "$fsl" "$fsw" "$fso" "$fex" "$fse" "$bla" "$bmx" "$fst" "$(ratio "$f99" "$c99")"
    printf '  %4d Hz r%d  FIFO 80:     cyclictest %s / %s / %s (late %s; steal %s ms)   tether-fw %s / %s / %s (late %s, of them during a detector stall %s, not %s; slips %s = %s late wake + %s overrun, exec %s, send %s; beside: late %s, max %s; steal %s ms; spin %s us: %s early / %s late, %s us CPU/s, sleep latency p99 %s, max %s)   p99 ratio %s\n' \
      "$hz" "$r" "$cr50" "$cr99" "$crmx" "$crlate" "$crst" "$fr50" "$fr99" "$frmx" "$frla" "$frim" "$frin" "$frsl" "$frsw" "$frso" "$frex" "$frse" "$brla" "$brmx" "$frst" "$frsp" "$frse_" "$frsl_" "$frsc" "$frsq" "$frsm" "$(ratio "$fr99" "$cr99")"
    if [[ -n ${J[fwrt0-$hz-$r]:-} ]]; then
      printf '  %4d Hz r%d  FIFO 80, --spin-us 0 (the old block, same cyclictest):   tether-fw %s / %s / %s (late %s, of them during a detector stall %s, not %s; slips %s = %s late wake + %s overrun, exec %s, send %s; beside: late %s, max %s; steal %s ms)   p99 ratio %s\n' \
        "$hz" "$r" "$g50" "$g99" "$gmx" "$gla" "$gim" "$gin" "$gsl" "$gsw" "$gso" "$gex" "$gse" "$bgla" "$bgmx" "$gst" "$(ratio "$g99" "$cr99")"
    fi
  done
done
verdict() {  # $1 = median ratio, $2 = goal ratio (<=), $3 = slips of all rounds (0: none in any)
  awk -v r="$1" -v g="$2" -v s="$3" 'BEGIN{ok = (r <= g) && (s == "-" || s == 0); print ok ? "met" : "NOT met"}'
}
total() { printf '%s\n' "$@" | awk '$1 ~ /^[0-9]+$/ {s += $1} END{print s + 0}'; }
untimed() { printf '%s\n' "$@" | awk '$1 !~ /^[0-9]+$/ && NF {n++} END{print n + 0}'; }  # blocks without times
echo
echo "| figure | load (1 min) | baseline (same run) | tether-fw now | goal | result |"
echo "| --- | --- | --- | --- | --- | --- |"
echo "| lockstep, unix bus, 90,000 steps, --rt, fw on CPU $LCPU_FW, plant on CPU $LCPU_PLANT | $(minmax ${LOADS[ls]}) | raw ping-pong ${PPM} round trips/s (same pinning, same --rt recipe) | ${LSM} steps/s = ${LSR}× (with CSV + bus log ${LSRR}×) | ≥ 0.65× | $(awk -v r="$LSR" 'BEGIN{print (r >= 0.65) ? "met" : "NOT met"}') |"
echo "| lockstep, unix bus, 90,000 steps, unpinned SCHED_OTHER | $(minmax ${LOADS[lsu]}) | raw ping-pong ${PPUM} round trips/s (unpinned) | ${LSUM} steps/s = ${LSUR}× | ≥ 0.65× | $(awk -v r="$LSUR" 'BEGIN{print (r >= 0.65) ? "met" : "NOT met"}') |"
row() {  # $1 = key, $2 = label
  local k=$1 mr ms spc=""
  mr=$(median ${RAT[$k]}) ms=$(total ${SLIP[$k]})
  [[ ${SPIN[$k]:-0} != 0 && ${SPIN[$k]:-0} != 0.0 && ${SPIN[$k]:-} != - ]] && spc="; the spin's CPU $(minmax ${SPC[$k]}) µs per s (cyclictest does not spin)"
  echo "| $2 | $(minmax ${LOADS[$k]}) | cyclictest $(minmax ${C99[$k]}) µs, $(minmax ${CLATE[$k]}) wake-ups ≥ 1 period late (steal $(minmax ${CSTEAL[$k]}) ms) | $(minmax ${F99[$k]}) µs ($(minmax ${RAT[$k]})×, median ${mr}×); $(minmax ${FLATE[$k]}) wake-ups ≥ 1 period late (beside it in the same block the stall detector $(minmax ${BLATE[$k]}); steal $(minmax ${STEAL[$k]}) ms); $(minmax ${SLIP[$k]}) slips in ${JITTER_S} s (missed deadlines: $(minmax ${SLW[$k]}) at the wake-up, $(minmax ${SLO[$k]}) overrun; of all ${ms} in ${ROUNDS} blocks: $(total ${SMACH[$k]}) the machine's, in blocks where the stall detector was late too, $(total ${SRIG[$k]}) the rig's, in clean blocks; event by event, of its late wake-ups $(total ${INS[$k]}) fell in a stall of the detector beside it (the machine's), $(total ${NOTS[$k]}) in none (the rig's)$( n=$(untimed ${INS[$k]}); (( n > 0 )) && echo ", $n blocks without times"))${spc} | ≤ 1.5×, 0 slips | $(verdict "$mr" 1.5 "$ms") |"
}
row f-1000 "wake-up p99, 1 kHz, SCHED_FIFO 80 (fw on CPU $CPU_FW above the plant at 70 on CPU $CPU_PLANT)"
row o-1000 "wake-up p99, 1 kHz, SCHED_OTHER, slice $SLICE_US µs (fw and cyclictest)"
row f-100 "wake-up p99, 100 Hz, SCHED_FIFO 80 (same placement${SPIN[f-100]:+, the --rt recipe: spin ${SPIN[f-100]} µs})"
row f0-100 "wake-up p99, 100 Hz, SCHED_FIFO 80 (same placement), --spin-us 0 (the old block)"
row o-100 "wake-up p99, 100 Hz, SCHED_OTHER, slice $SLICE_US µs"
echo
echo "bench-rig: $ROUNDS rounds in ${SECONDS} s; re-run: scripts/bench-rig.sh --build-dir $BUILD_DIR --rounds $ROUNDS --jitter-s $JITTER_S --cpus $CPUS --lockstep-cpus $LCPUS --slice-us $SLICE_US"
if [[ $JSON == 1 ]]; then
  printf '{"pingpong_round_trips_per_s":%s,"lockstep_steps_per_s":%s,"lockstep_recording_steps_per_s":%s,"lockstep_ratio":%s,"lockstep_recording_ratio":%s,"pingpong_unpinned_round_trips_per_s":%s,"lockstep_unpinned_steps_per_s":%s}\n' \
    "$PPM" "$LSM" "$LSRM" "$LSR" "$LSRR" "$PPUM" "$LSUM"
fi
