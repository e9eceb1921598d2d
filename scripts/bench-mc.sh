#!/usr/bin/env bash
# Monte Carlo throughput (build-bench/bench/mc/tether_bench_mc, Google Benchmark): per-run cost
# of the Fig. 6 maneuver (25 h, 1 s period) through tether-mc's offline path against a lone
# tether-sim maneuver integration measured in the same run, and a 40-run campaign on 1 and 2
# threads (parallel efficiency = runs/s on 2 threads / (2 x runs/s on 1)). Medians of
# --repetitions (default 5). Builds build-bench/ (TETHER_BENCH=ON) when needed.
# The campaign's parallel efficiency is given from the CPU time of all threads per run (the pool's
# own overhead, little affected by other processes) and from wall time (which the load decides).
# Also one run with every truth effect of the ladder on (OML, offset dipole, thermal, ...), and
# the load average before and after (the figures are CPU-time medians; on a loaded machine the
# wall-clock campaign rates, and so the parallel efficiency, say more about the load).
#   scripts/bench-mc.sh [--repetitions N] [--build DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
reps=5
build=build-bench
while [[ $# -gt 0 ]]; do
  case $1 in
    --repetitions) reps=${2:?--repetitions needs a value}; [[ $reps =~ ^[1-9][0-9]*$ && $reps -ge 3 ]] || { echo "bench-mc.sh: error: --repetitions must be a whole number >= 3 (medians)" >&2; exit 2; }; shift 2 ;;
    --build) build=${2:?--build needs a directory}; shift 2 ;;
    -h|--help) sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "bench-mc.sh: error: unknown argument $1" >&2; exit 2 ;;
  esac
done
export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$PWD}
if [[ ! -f $build/CMakeCache.txt ]]; then
  cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DTETHER_BENCH=ON >/dev/null
fi
cmake --build "$build" -j2 --target tether_bench_mc >/dev/null
out=$(mktemp)
trap 'rm -f "$out"' EXIT
load_before=$(cut -d' ' -f1-3 /proc/loadavg)
"$build"/bench/mc/tether_bench_mc --benchmark_repetitions="$reps" \
  --benchmark_report_aggregates_only=true --benchmark_format=json >"$out"
load_after=$(cut -d' ' -f1-3 /proc/loadavg)
python3 - "$out" "$load_before" "$load_after" "$reps" <<'PY'
import json, sys
b = {x["run_name"]: x for x in json.load(open(sys.argv[1]))["benchmarks"] if x.get("aggregate_name") == "median"}
print(f"load average (1, 5, 15 min): before {sys.argv[2]}, after {sys.argv[3]} (2 CPUs)")
def get(prefix):
    return next(v for k, v in b.items() if k == prefix or k.startswith(prefix + "/"))
sim, mc = get("BM_TetherSimManeuver"), get("BM_McOfflineRun")
noest = get("BM_McOfflineRunNoEstimator")
eff = get("BM_McOfflineRunAllTruthEffects")
every = get("BM_McOfflineRunEveryTruthEffect")
one, two = get("BM_McCampaign40/1"), get("BM_McCampaign40/2")
print(f"lone tether-sim maneuver (25 h, 1 s): {sim['cpu_time']:.2f} ms CPU ({sim['runs/s']:.1f} runs/s)")
print(f"tether-mc offline run (Plant + Controller): {mc['cpu_time']:.2f} ms CPU ({mc['runs/s']:.1f} runs/s)")
print(f"tether-mc offline run without the estimator (estimator.enabled = 0, like for like with the lone run): "
      f"{noest['cpu_time']:.2f} ms CPU ({noest['runs/s']:.1f} runs/s), ratio to lone {noest['cpu_time'] / sim['cpu_time']:.2f}x; "
      f"the estimator's share of the default run: {mc['cpu_time'] - noest['cpu_time']:.2f} ms")
print(f"tether-mc offline run, every truth effect on (corotating plasma, tip mass, e = 0.01): "
      f"{eff['cpu_time']:.2f} ms CPU ({eff['runs/s']:.1f} runs/s)")
print(f"tether-mc offline run, every truth effect of the ladder on (+ offset dipole, OML, tether "
      f"temperature, bank heat): {every['cpu_time']:.2f} ms CPU ({every['runs/s']:.2f} runs/s)")
print(f"per-run cost ratio: {mc['cpu_time'] / sim['cpu_time']:.2f}x (goal <= 1.2x)")
r1, r2 = one["runs/s"], two["runs/s"]
c1, c2 = one["cpu_ms/run"], two["cpu_ms/run"]
print(f"campaign of 40 runs (thread pool), CPU time of all threads per run: 1 thread {c1:.2f} ms, "
      f"2 threads {c2:.2f} ms; parallel efficiency from CPU time {c1 / c2 * 100:.0f} % (goal >= 90 %)")
print(f"campaign of 40 runs, wall: 1 thread {r1:.1f} runs/s, 2 threads {r2:.1f} runs/s; "
      f"parallel efficiency from wall time {r2 / (2 * r1) * 100:.0f} % (load-dependent)")
print(f"10,000 runs on 2 threads: {10000 / r2:.0f} s here (goal <= 30 s, 330 runs/s); "
      f"from the CPU time per run on 2 idle cores: {10000 * mc['cpu_time'] / 1e3 / 2:.0f} s "
      f"(estimator off: {10000 * noest['cpu_time'] / 1e3 / 2:.0f} s)")
print(f"repetitions: {sys.argv[4]}; figures are medians; CPU times are per run")
PY
