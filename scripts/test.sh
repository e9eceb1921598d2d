#!/usr/bin/env bash
# The README's test command: installs what is missing, builds, and passes every test:
#   1. release build, every ctest test except those that need a real CAN interface (label vcan);
#   2. the vcan tests: natively where vcan0 exists or can be created, otherwise inside a small
#      qemu VM with a real vcan0 (scripts/vcan-vm.sh); if neither works this FAILS;
#   2b. the full fault campaign on the unix bus (scripts/fault-campaign.sh --mode both: every
#      fault in lockstep, two at a time (--jobs 2), the wall-clock ones once in real time at
#      x1800, one at a time), with no other test beside it (the background builds take idle CPU only);
#      its vcan-only scenarios are a vcan-labelled test (fault_campaign_vcan) of stage 2;
#   (the sanitizer trees of stages 3 and 3b are built in the background at SCHED_IDLE from the end
#   of stage 1's build on, by scripts/lib/sanitizer-builds.sh: they take only the CPU that stages
#   1-2b leave idle, above all the real-time half of the campaign and the VM; stage 3 waits for it)
#   3. the whole suite again under AddressSanitizer + UndefinedBehaviorSanitizer (build-asan/, clang),
#      except the VM-booting script tests (label vm) and the wall-clock rig scenarios (label
#      realtime), which check timing and run in stage 1; the lockstep scenarios cover the same code;
#      the same build also holds the libFuzzer targets of stage 4 (one clang build serves both);
#   3b. the threaded parts (telemetry ring and writer thread, the plant's line writer, the state-file
#      writer, asynchronous logging inside tether-fw's run) under ThreadSanitizer (build-tsan/);
#   4. libFuzzer targets, built in stage 3's build-asan/, each run for a bounded time (scripts/fuzz.sh --reuse).
#   The Slurm test (label slurm: a single-node cluster started by the test, a 4-task tether-mc
#   job array and its merge; tests/mc/slurm_array_test.sh) runs in stage 1 and again in stage 3
#   with the sanitized tether-mc; stages never overlap (the background builds run no test), so its
#   fixed ports are free.
# Ends with one line "test.sh: N passed, M failed".
#
#   scripts/test.sh            the whole run above (must stay under 40 minutes on a 2-core host;
#                              idle: 1623 s with the background sanitizer builds, 7b0e84d 2427 s;
#                              stage costs and cuts: README "The two commands")
#   scripts/test.sh --quick    for iteration: setup, the release build and stage 1 without the
#                              VM-booting tests (ctest -LE 'vcan|vm'); no vcan stage, no fault
#                              campaign, no sanitizers, no fuzzing; the same summary line
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
QUICK=0
case ${1:-} in
  "") ;;
  --quick) QUICK=1 ;;
  -h|--help) awk 'NR == 1 { next } /^#/ { sub(/^# ?/, ""); print; next } { exit }' "$0"; exit 0 ;;
  *) echo "test.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
esac
(($# <= 1)) || { echo "test.sh: one argument at most (see --help)" >&2; exit 2; }
JOBS=${JOBS:-$(nproc)}
FUZZ_SECONDS=${FUZZ_SECONDS:-5}
RESULTS=$ROOT/build/test-results
started=$(date +%s)

section() { printf '\n=== %s (t=%ds)\n' "$*" $(( $(date +%s) - started )); }

# The sanitizer builds in the background (scripts/lib/sanitizer-builds.sh), in their own process
# group in this session, stopped with it on every exit path of this script.
BG=$ROOT/build/sanitizer-builds
bg_pid=
stop_background() { [[ -z $bg_pid ]] || kill -- "-$bg_pid" 2>/dev/null || true; }
trap stop_background EXIT
trap 'echo "test.sh: interrupted"; exit 130' INT TERM
start_sanitizer_builds() {
  local prio=(chrt --idle 0) how="SCHED_IDLE (chrt --idle 0)"
  if ! chrt --idle 0 true 2>/dev/null; then prio=(nice -n 19); how="nice 19 (chrt --idle 0 was refused here)"; fi
  rm -rf "$BG"; mkdir -p "$BG"
  # Its own process group (job control on for this one start), to be stopped whole; NOT its own
  # session (setsid): a new session is a new autogroup (kernel.sched_autogroup_enabled), which the
  # scheduler weighs equal to this one, and SCHED_IDLE would hold only inside it (measured: two
  # idle-class loops in their own session took 2/3 of both CPUs from two normal ones; 0.3 % here).
  set -m
  "${prio[@]}" bash scripts/lib/sanitizer-builds.sh "$BG" "$JOBS" </dev/null &
  bg_pid=$!
  set +m
  echo "test.sh: building build-asan/ (ASan + UBSan, fuzz targets), then build-tsan/, in the background at $how while the stages below run; logs: $BG/{asan,tsan}.log"
}
await_build() {  # NAME: waits for the background build NAME; its log's tail and exit 1 if it failed
  local name=$1 t0 rc
  t0=$(date +%s)
  while [[ ! -e $BG/$name.rc ]]; do
    if ! kill -0 "$bg_pid" 2>/dev/null && [[ ! -e $BG/$name.rc ]]; then
      echo "test.sh: the background sanitizer builds ended before the $name build finished (log: $BG/$name.log)"
      tail -n 40 "$BG/$name.log" 2>/dev/null || true
      exit 1
    fi
    sleep 1
  done
  rc=$(cat "$BG/$name.rc")
  echo "test.sh: $name build: $(cat "$BG/$name.s") s in the background (log $BG/$name.log), $(( $(date +%s) - t0 )) s of it waited for here; exit status $rc"
  if [[ $rc != 0 ]]; then
    tail -n 60 "$BG/$name.log"
    echo "test.sh: the $name build failed (exit $rc)"
    exit 1
  fi
  tail -n 1 "$BG/$name.log"
}

section "setup"
scripts/setup.sh

section "release build"
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$JOBS"
rm -rf "$RESULTS"; mkdir -p "$RESULTS"

section "unit and integration tests (release)"
source scripts/lib/unix-qlen.sh
raise_unix_qlen 512
campaign_rc=0
if ((QUICK)); then
  release_rc=0
  ctest --test-dir build -LE 'vcan|vm' -j"$JOBS" --output-on-failure --output-junit "$RESULTS/release.xml" ||
    release_rc=$?
  [[ -s $RESULTS/release.xml ]] || { echo "test.sh: ctest wrote no results (exit $release_rc)"; exit 1; }
else
  start_sanitizer_builds
  ctest --test-dir build -LE vcan -j"$JOBS" --output-on-failure --output-junit "$RESULTS/release.xml"

  section "vcan tests"
  scripts/vcan-tests.sh build "$RESULTS/vcan.xml"

  section "fault campaign (unix bus: lockstep and real time)"
  scripts/fault-campaign.sh --mode both --jobs 2 --junit "$RESULTS/fault-campaign.xml" \
    --out "$ROOT/build/fault-campaign" || campaign_rc=$?
  [[ -s $RESULTS/fault-campaign.xml ]] || { echo "test.sh: the fault campaign wrote no results (exit $campaign_rc)"; exit 1; }

  section "sanitizer build (ASan + UBSan, clang; also the fuzz targets)"
  await_build asan
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    ctest --test-dir build-asan -LE 'vcan|vm|realtime' -j"$JOBS" --output-on-failure --output-junit "$RESULTS/asan.xml"

  section "thread sanitizer (telemetry ring and writer, plant line writer, state-file writer, async logging)"
  await_build tsan
  TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1 \
    ctest --test-dir build-tsan -R '^(TelemetryThreads|LineWriter|StateFile|FwApp)\.' -j"$JOBS" \
    --output-on-failure --output-junit "$RESULTS/tsan.xml"

  section "fuzzing (${FUZZ_SECONDS}s per target)"
  scripts/fuzz.sh --seconds "$FUZZ_SECONDS" --build-dir build-asan --reuse --jobs "$JOBS"
fi

section "summary"
passed=0; failed=0
for x in "$RESULTS"/*.xml; do
  t=$(grep -o 'tests="[0-9]*"' "$x" | head -1 | tr -dc 0-9)
  f=$(grep -o 'failures="[0-9]*"' "$x" | head -1 | tr -dc 0-9)
  passed=$((passed + ${t:-0} - ${f:-0})); failed=$((failed + ${f:-0}))
done
# every failed case by name, so that the tail of the log says what failed
(cd "$ROOT/scripts" && python3 -m rig.junit "$RESULTS"/*.xml) || true
((campaign_rc == 0)) || echo "test.sh: the fault campaign exited with status $campaign_rc"
echo "total wall time: $(( $(date +%s) - started )) s"
echo "test.sh: $passed passed, $failed failed"
[[ $failed -eq 0 && $campaign_rc -eq 0 ]]
