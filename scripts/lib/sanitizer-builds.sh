#!/usr/bin/env bash
# scripts/lib/sanitizer-builds.sh STATUS_DIR JOBS
# The two sanitizer trees of scripts/test.sh, one after the other:
#   asan: build-asan/, clang, ASan + UBSan, RelWithDebInfo (line tables only), also the libFuzzer
#         targets (one clang build serves the sanitizer suite and scripts/fuzz.sh --reuse);
#   tsan: build-tsan/, gcc, ThreadSanitizer, the three test programs of the threaded parts.
# Each step writes STATUS_DIR/NAME.log (configure and build output), then STATUS_DIR/NAME.s (its
# wall seconds) and, last, STATUS_DIR/NAME.rc (its exit status; written by rename, so a reader
# that sees it sees it whole). A failed asan step does not stop the tsan step.
# scripts/test.sh starts this in the background at SCHED_IDLE while its wall-clock stages run
# (the vcan VM, the real-time fault campaign), so that the builds take only CPU those stages
# leave idle; it waits for NAME.rc before the stage that needs the tree.
set -uo pipefail
(($# == 2)) || { echo "sanitizer-builds.sh: usage: sanitizer-builds.sh STATUS_DIR JOBS" >&2; exit 2; }
dir=$1 jobs=$2
[[ -d $dir ]] || { echo "sanitizer-builds.sh: $dir is not a directory" >&2; exit 2; }
[[ $jobs =~ ^[1-9][0-9]*$ ]] || { echo "sanitizer-builds.sh: JOBS must be a positive integer, got '$jobs'" >&2; exit 2; }
cd "$(dirname "$0")/../.."

step() {  # NAME COMMAND...
  local name=$1 t0 rc=0
  shift
  t0=$(date +%s)
  "$@" > "$dir/$name.log" 2>&1 || rc=$?
  echo $(( $(date +%s) - t0 )) > "$dir/$name.s"
  echo "$rc" > "$dir/$name.rc.tmp" && mv "$dir/$name.rc.tmp" "$dir/$name.rc"
}

asan() {
  CC=clang CXX=clang++ cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DTETHER_SANITIZE=ON -DTETHER_FUZZ=ON -DTETHER_BENCH=OFF &&
    cmake --build build-asan -j"$jobs"
}

tsan() {
  cmake -S . -B build-tsan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTETHER_TSAN=ON \
    -DTETHER_BENCH=OFF &&
    cmake --build build-tsan -j"$jobs" --target tether_fw_thread_tests plant_line_writer_test tether_fw_app_tests
}

step asan asan
step tsan tsan
