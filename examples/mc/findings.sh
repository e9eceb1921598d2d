#!/usr/bin/env bash
# The README's Monte Carlo findings, regenerated: the six dispersion campaigns
# (examples/mc/fig{5,6,7}_truth_{5,10}pct_noise.toml) and the fault campaign
# (examples/mc/fig6_fault.toml with each fault the plant offers substituted) at RUNS runs each
# (default 1000), then both Markdown tables on stdout; each campaign's folder (runs.jsonl,
# summary.json) stays under OUT (default out/mc-findings).
#   examples/mc/findings.sh [--runs N] [--threads T] [--out DIR] [--tether-mc PATH]
set -euo pipefail
cd "$(dirname "$0")/../.."
runs=1000 threads=0 out=out/mc-findings mc=build/mc/tether-mc
while [[ $# -gt 0 ]]; do
  case $1 in
    --runs) runs=${2:?}; shift 2 ;;
    --threads) threads=${2:?}; shift 2 ;;
    --out) out=${2:?}; shift 2 ;;
    --tether-mc) mc=${2:?}; shift 2 ;;
    *) echo "findings.sh: error: unknown argument $1" >&2; exit 2 ;;
  esac
done
[[ $runs =~ ^[1-9][0-9]*$ ]] || { echo "findings.sh: error: --runs must be a whole number >= 1" >&2; exit 2; }
[[ -x $mc ]] || { echo "findings.sh: error: $mc not found (build tether-mc first)" >&2; exit 1; }
thr=()
[[ $threads == 0 ]] || thr=(--threads "$threads")
mkdir -p "$out"
t0=$(date +%s)
run() {  # folder campaign
  local rc=0
  "$mc" run "$2" --runs "$runs" "${thr[@]}" --quiet --out "$out/$1" >/dev/null || rc=$?
  # 4: a criterion failed, which is a finding, not an error
  [[ $rc == 0 || $rc == 4 ]] || { echo "findings.sh: error: tether-mc run $2 exited $rc" >&2; exit 1; }
}
for fig in 5 6 7; do
  for pct in 5 10; do run "fig${fig}_${pct}pct" "examples/mc/fig${fig}_truth_${pct}pct_noise.toml"; done
done
faults=("sensor.stuck_at -0.5" "sensor.stuck_hold 0" "sensor.bias_step 0.0349" "sensor.noise_burst 0.01"
        "sensor.nan 0" "sensor.out_of_range 10" "sensor.dropout 0" "actuator.stuck_at 300"
        "actuator.stuck_open 0")
for f in "${faults[@]}"; do
  read -r kind value <<<"$f"
  sed -e "s/^kind = .*/kind = \"$kind\"/" -e "s/^value = .*/value = $value/" \
    -e "s/^name = .*/name = \"fig6-fault-$kind\"/" examples/mc/fig6_fault.toml > "$out/fault-$kind.toml"
  run "fault-$kind" "$out/fault-$kind.toml"
done
wall=$(( $(date +%s) - t0 ))
python3 - "$out" "$runs" "$wall" "${faults[@]}" <<'PY'
import json, os, sys
out, runs, wall, faults = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4:]
def s(d): return json.load(open(os.path.join(out, d, "summary.json")))
def f(v, n=2):
    return ("%d" % round(v)) if abs(v - round(v)) < 1e-9 else ("%.*f" % (n, v))
print("| maneuver (`*_truth_{5,10}pct_noise.toml`) | runs | ok | ok fraction [95 % Wilson] | settle p50 / p90 / p99 (h) | Res_u range (Ω) | saturated p50 / max (s) | final error p50 / p90 (deg) | SAFE p90 (s) |")
print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
for fig in (5, 6, 7):
    for pct in (5, 10):
        j = s("fig%d_%dpct" % (fig, pct)); m = j["metrics"]; w = j["ok_fraction_wilson95"]
        st, fe = m["settle_time_h"], m["final_error_deg"]
        print("| Fig. %d, %d %% | %d | %d | %.3f [%.3f, %.3f] | %s / %s / %s | %s … %s | %s / %s | %.1f / %.1f | %s |" % (
            fig, pct, j["runs"], j["ok"], j["ok_fraction"], w[0], w[1], f(st["p50"]), f(st["p90"]), f(st["p99"]),
            f(m["min_res_u_ohm"]["min"], 1), f(m["max_res_u_ohm"]["max"], 1),
            f(m["saturated_s"]["p50"]), f(m["saturated_s"]["max"]), fe["p50"], fe["p90"], f(m["safe_s"]["p90"])))
print()
print("| fault | runs | ok | ok fraction [95 % Wilson] | settle p50 / p90 / p99 (h) | final error p50 / max (deg) | SAFE p50 / max (s) |")
print("| --- | --- | --- | --- | --- | --- | --- |")
for fv in faults:
    kind, value = fv.split()
    j = s("fault-" + kind); m = j["metrics"]; w = j["ok_fraction_wilson95"]
    st, fe = m["settle_time_h"], m["final_error_deg"]
    label = kind + ("" if value == "0" else " " + value)
    print("| %s | %d | %d | %.3f [%.3f, %.3f] | %s / %s / %s | %.3f / %.2f | %s / %s |" % (
        label, j["runs"], j["ok"], j["ok_fraction"], w[0], w[1], f(st["p50"]), f(st["p90"]), f(st["p99"]),
        fe["p50"], fe["max"], f(m["safe_s"]["p50"]), f(m["safe_s"]["max"])))
print()
print("findings.sh: %d campaigns of %d runs in %d s wall" % (6 + len(faults), runs, wall))
PY
