#!/usr/bin/env bash
# Builds every libFuzzer target (fuzz/fuzz_*.cpp) with clang and runs each for a bounded time.
#   scripts/fuzz.sh [--seconds N] [--build-dir DIR] [--jobs J] [--reuse]
# Defaults: 10 s per target, build-fuzz/ in the repository, -j2. Configures the whole project with
# CC=clang CXX=clang++ -DTETHER_FUZZ=ON -DTETHER_BENCH=OFF but builds only the fuzz targets.
# --reuse: DIR is already configured with clang and -DTETHER_FUZZ=ON (scripts/test.sh's build-asan/,
# which is also the ASan/UBSan suite's build): no reconfiguration, only the fuzz targets are brought
# up to date in it.
# Corpora: fuzz/corpus/<target>/ (committed seeds, read only) + DIR/fuzz-corpus/<target>/ (grows).
# Runs J targets at a time (--jobs; each for the full N seconds). Prints one line per target, in
# order (execs, coverage); exits 1 on any crash, leak, timeout or build error, naming the
# reproducer in DIR/fuzz-artifacts/.
set -euo pipefail

seconds=10
jobs=2
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$repo/build-fuzz"
reuse=0
while [[ $# -gt 0 ]]; do
  case "$1" in
    --seconds) seconds="${2:?--seconds needs a value}"; shift 2 ;;
    --build-dir) build="$(realpath -m "${2:?--build-dir needs a value}")"; shift 2 ;;
    --jobs) jobs="${2:?--jobs needs a value}"; shift 2 ;;
    --reuse) reuse=1; shift ;;
    -h|--help) sed -n '2,12p' "$0"; exit 0 ;;
    *) echo "fuzz.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
[[ "$seconds" =~ ^[0-9]+$ && "$seconds" -gt 0 ]] || { echo "fuzz.sh: --seconds must be a positive integer" >&2; exit 2; }
[[ "$jobs" =~ ^[0-9]+$ && "$jobs" -gt 0 ]] || { echo "fuzz.sh: --jobs must be a positive integer" >&2; exit 2; }
command -v clang++ >/dev/null || { echo "fuzz.sh: clang++ not found (scripts/setup.sh installs clang)" >&2; exit 1; }

if ((reuse)); then
  grep -q '^TETHER_FUZZ:BOOL=ON$' "$build/CMakeCache.txt" 2>/dev/null || {
    echo "fuzz.sh: --reuse: $build is not a build configured with -DTETHER_FUZZ=ON" >&2; exit 1; }
  grep -q '^CMAKE_CXX_COMPILER:.*clang' "$build/CMakeCache.txt" || {
    echo "fuzz.sh: --reuse: $build is not a clang build" >&2; exit 1; }
else
  CC=clang CXX=clang++ cmake -S "$repo" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DTETHER_FUZZ=ON -DTETHER_BENCH=OFF -DTETHER_SANITIZE=OFF >"$build.configure.log" 2>&1 || {
    echo "fuzz.sh: configure failed, see $build.configure.log" >&2; tail -20 "$build.configure.log" >&2; exit 1; }
fi

mapfile -t targets < <(grep -v '^$' "$build/fuzz_targets.txt" 2>/dev/null || true)
if [[ ${#targets[@]} -eq 0 ]]; then
  echo "fuzz.sh: no fuzz targets found (fuzz/fuzz_*.cpp)" >&2
  exit 1
fi
cmake --build "$build" --target "${targets[@]}" -j "$jobs" >"$build/fuzz-build.log" 2>&1 || {
  echo "fuzz.sh: build failed, see $build/fuzz-build.log" >&2; grep -m20 -E 'error|FAILED' "$build/fuzz-build.log" >&2; exit 1; }

mkdir -p "$build/fuzz-artifacts" "$build/fuzz-logs"
# One target: runs it for $seconds and writes its result line to fuzz-logs/<target>.result.
run_target() {
  local t=$1 corpus="$build/fuzz-corpus/$1" log="$build/fuzz-logs/$1.log" rc=0 bin execs cov ft artifact
  local seeds=()
  mkdir -p "$corpus"
  [[ -d "$repo/fuzz/corpus/$t" ]] && seeds+=("$repo/fuzz/corpus/$t")
  bin="$(find "$build" -type f -name "$t" -perm -u+x | head -1)"
  "$bin" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix="$build/fuzz-artifacts/$t-" "$corpus" "${seeds[@]}" >"$log" 2>&1 || rc=$?
  execs="$(grep -oP 'stat::number_of_executed_units:\s*\K[0-9]+' "$log" | tail -1 || true)"
  cov="$(grep -oP '\bcov: \K[0-9]+' "$log" | tail -1 || true)"
  ft="$(grep -oP '\bft: \K[0-9]+' "$log" | tail -1 || true)"
  if [[ $rc -ne 0 ]]; then
    artifact="$(grep -oP 'Test unit written to \K\S+' "$log" | tail -1 || true)"
    printf 'FAIL %-40s rc=%d execs=%s cov=%s artifact=%s log=%s\n' "$t" "$rc" "${execs:-?}" "${cov:-?}" "${artifact:-none}" "$log"
  else
    printf 'ok   %-40s %ss execs=%s cov=%s ft=%s\n' "$t" "$seconds" "${execs:-?}" "${cov:-?}" "${ft:-?}"
  fi >"$build/fuzz-logs/$t.result"
}
# --jobs targets at a time (each one process, each for the full $seconds): on 2 cores the stage
# takes half the wall time of one after the other. Results print in the targets' order.
for t in "${targets[@]}"; do rm -f "$build/fuzz-logs/$t.result"; done
running=0
for t in "${targets[@]}"; do
  if ((running >= jobs)); then wait -n || true; running=$((running - 1)); fi
  run_target "$t" &
  running=$((running + 1))
done
wait
failed=0
for t in "${targets[@]}"; do
  if [[ -s "$build/fuzz-logs/$t.result" ]]; then
    cat "$build/fuzz-logs/$t.result"
    grep -q '^FAIL' "$build/fuzz-logs/$t.result" && failed=1
  else
    printf 'FAIL %-40s no result (see %s)\n' "$t" "$build/fuzz-logs/$t.log"; failed=1
  fi
done
exit $failed
