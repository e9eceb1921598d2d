#!/usr/bin/env bash
# Physics speed, measured in one run:
#   - Google Benchmark tether_bench_physics (RK4 plant step, 400-day natural damping with
#     Runge-Kutta-Fehlberg 7(8) = the speed goal's run, Dormand-Prince 5(4) and Bulirsch-Stoer,
#     25-h maneuver), REPS repetitions, medians of CPU time;
#   - the same 400-day natural-damping run with SciPy's solve_ivp (DOP853 = Dormand-Prince 8(5,3),
#     the high-order comparison of the speed goal; rtol = atol = 1e-10, scaled state, 60 s check
#     grid) via Debian's /usr/bin/python3;
#   - the ratio SciPy DOP853 / C++ rkf78 (CPU time; wall time beside it), the step counts of
#     both, and the final angles (must agree within 1e-3 deg), with the load average.
# Targets: <= 100 ns per RK4 step, ratio >= 200 against DOP853. Prints "MET"/"MISSED" per target;
# exits non-zero only if something failed to run, or with --strict when a target is missed.
# Usage: scripts/bench-physics.sh [--build DIR] [--reps N] [--scipy-reps N] [--strict]
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=build-bench
REPS=5
SCIPY_REPS=1
STRICT=0
while [[ $# -gt 0 ]]; do
  case "$1" in
    --build) BUILD=$2; shift 2 ;;
    --reps) REPS=$2; shift 2 ;;
    --scipy-reps) SCIPY_REPS=$2; shift 2 ;;
    --strict) STRICT=1; shift ;;
    *) echo "bench-physics.sh: unknown option '$1'" >&2; exit 2 ;;
  esac
done
[[ $REPS =~ ^[1-9][0-9]*$ && $SCIPY_REPS =~ ^[1-9][0-9]*$ ]] || {
  echo "bench-physics.sh: --reps and --scipy-reps need a positive integer" >&2; exit 2; }
PY=/usr/bin/python3
$PY -c 'import scipy' 2>/dev/null || { echo "bench-physics.sh: $PY has no scipy (apt-get install python3-scipy)" >&2; exit 1; }

if [[ ! -x $BUILD/bench/physics/tether_bench_physics ]]; then
  cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release -DTETHER_BENCH=ON >/dev/null
fi
cmake --build "$BUILD" --target tether_bench_physics -j"${JOBS:-2}" >/dev/null
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT

LOAD_BEFORE=$(cut -d' ' -f1-3 /proc/loadavg)
echo "== C++ (Boost.Odeint), $REPS repetitions"
"$BUILD"/bench/physics/tether_bench_physics --benchmark_repetitions="$REPS" \
  --benchmark_report_aggregates_only=true --benchmark_out="$OUT/cpp.json" \
  --benchmark_out_format=json >/dev/null
echo "== SciPy solve_ivp, $SCIPY_REPS run(s) of 400 days"
for ((i = 0; i < SCIPY_REPS; i++)); do
  $PY bench/physics/scipy_natural.py --days 400 --rtol 1e-10 --method DOP853 >>"$OUT/scipy.jsonl"
done

LOAD_AFTER=$(cut -d' ' -f1-3 /proc/loadavg)
$PY - "$OUT/cpp.json" "$OUT/scipy.jsonl" "$STRICT" "$LOAD_BEFORE" "$LOAD_AFTER" <<'PYEOF'
import json, statistics, sys
cpp = json.load(open(sys.argv[1]))
runs = [json.loads(l) for l in open(sys.argv[2]) if l.strip()]
strict = sys.argv[3] == "1"
unit = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}
med = {}
for b in cpp["benchmarks"]:
    if b.get("aggregate_name") == "median":
        name = b["run_name"]
        med[name] = {"cpu_s": b["cpu_time"] * unit[b["time_unit"]],
                     "real_s": b["real_time"] * unit[b["time_unit"]],
                     **{k: v for k, v in b.items() if k in ("steps", "last_above_5deg_days",
                        "last_above_1deg_days", "max_theta_deg", "final_theta_deg", "settle_h")}}
print(f"load average (1, 5, 15 min): before {sys.argv[4]}, after {sys.argv[5]} (2 CPUs)")
def show(name, label, scale, u):
    m = med[name]
    print(f"{label:44s} median cpu {m['cpu_s']*scale:10.2f} {u}   (wall {m['real_s']*scale:10.2f} {u})")
print()
show("BM_Rk4PlantStep", "RK4 plant step (circular orbit)", 1e9, "ns")
show("BM_Rk4PlantStepElliptic", "RK4 plant step (Kepler orbit)", 1e9, "ns")
show("BM_ControlLaw", "Eq. 13 control law", 1e9, "ns")
show("BM_Equilibria", "all equilibria + eigenvalues", 1e6, "us")
show("BM_Maneuver25Hours", "25-h maneuver, dt 1 s", 1e3, "ms")
sp_cpu = statistics.median(r["cpu_s"] for r in runs)
sp_wall = statistics.median(r["wall_s"] for r in runs)
r0 = runs[0]
print()
print("400-day natural damping (Fig. 4), rtol = atol = 1e-10, 60 s check grid:")
print(f"  {'integrator':46s} {'cpu ms':>9s} {'wall ms':>9s} {'steps':>8s} {'final deg':>12s} {'last>5 d':>9s} {'max deg':>8s}")
rows = [("BM_Natural400DaysFehlberg78/10", "C++ rkf78: Runge-Kutta-Fehlberg 7(8) [goal run]"),
        ("BM_Natural400Days/10", "C++ dopri5: Dormand-Prince 5(4)"),
        ("BM_Natural400DaysBulirschStoer/10", "C++ bulirsch_stoer (tether-sim default)")]
for name, label in rows:
    m = med[name]
    print(f"  {label:46s} {m['cpu_s']*1e3:9.1f} {m['real_s']*1e3:9.1f} {m['steps']:8.0f} "
          f"{m['final_theta_deg']:12.6f} {m['last_above_5deg_days']:9.3f} {m['max_theta_deg']:8.3f}")
print(f"  {'SciPy solve_ivp DOP853 (8(5,3)), ' + str(len(runs)) + ' run(s)':46s} {sp_cpu*1e3:9.1f} {sp_wall*1e3:9.1f} "
      f"{r0['steps']:8d} {r0['final_theta_deg']:12.6f} {r0['last_above_5deg_days']:9.3f} {r0['max_theta_deg']:8.3f}"
      f"   ({r0['nfev']} evaluations)")
nat = med["BM_Natural400DaysFehlberg78/10"]
dp = med["BM_Natural400Days/10"]
bs = med["BM_Natural400DaysBulirschStoer/10"]
ratio = sp_cpu / nat["cpu_s"]
ratio_wall = sp_wall / nat["real_s"]
rk4_ns = med["BM_Rk4PlantStep"]["cpu_s"] * 1e9
FINAL_TOL_DEG = 1e-3   # both at rtol 1e-10 over 400 days (rkf78 moves 1.5e-4 deg when rtol is halved)
d_final = abs(nat["final_theta_deg"] - r0["final_theta_deg"])
agree = d_final <= FINAL_TOL_DEG and \
        abs(nat["last_above_5deg_days"] - r0["last_above_5deg_days"]) < 1e-3 and \
        abs(nat["max_theta_deg"] - r0["max_theta_deg"]) < 0.1
print()
print(f"ratio SciPy DOP853 / C++ rkf78 (cpu): {ratio:.0f}x   (wall: {ratio_wall:.0f}x)   target >= 200x: {'MET' if ratio >= 200 else 'MISSED'}")
print(f"  same SciPy run against C++ dopri5: {sp_cpu / dp['cpu_s']:.0f}x, against C++ bulirsch_stoer: {sp_cpu / bs['cpu_s']:.0f}x (cpu)")
print(f"RK4 step: {rk4_ns:.1f} ns   target <= 100 ns: {'MET' if rk4_ns <= 100 else 'MISSED'}")
print(f"results agree: final angle rkf78 - DOP853 = {nat['final_theta_deg'] - r0['final_theta_deg']:.2e} deg "
      f"(tolerance {FINAL_TOL_DEG:g} deg), last >5 deg within 1e-3 day, max within 0.1 deg "
      f"(the max is sampled on the check grid and the step ends): {'yes' if agree else 'NO'}")
if not agree:
    sys.exit(1)
if strict and (ratio < 200 or rk4_ns > 100):
    sys.exit(3)
PYEOF
