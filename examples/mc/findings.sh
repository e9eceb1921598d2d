#!/usr/bin/env bash
# The README's Monte Carlo findings, regenerated: the six dispersion campaigns
# (examples/mc/fig{5,6,7}_truth_{5,10}pct_noise.toml) and the fault campaign
# (examples/mc/fig6_fault.toml with each fault the plant offers substituted) at RUNS runs each
# (default 1000), then both Markdown tables on stdout; each campaign's folder (runs.jsonl,
# summary.json) stays under OUT (default out/mc-findings).
# --mintime: instead, the minimum-time law's six campaigns
# (examples/mc/fig{5,6,7}_truth_{5,10}pct_noise_mintime.toml: the estimator told the sensor's
# noise, torque scale on) and the paper's law with the same configuration (each file with
# `law = 1` replaced by `law = 0`, written to OUT), then their table on stdout.
#   examples/mc/findings.sh [--runs N] [--threads T] [--out DIR] [--tether-mc PATH] [--mintime]
set -euo pipefail
cd "$(dirname "$0")/../.."
runs=1000 threads=0 out=out/mc-findings mc=build/mc/tether-mc mintime=0
while [[ $# -gt 0 ]]; do
  case $1 in
    --runs) runs=${2:?}; shift 2 ;;
    --threads) threads=${2:?}; shift 2 ;;
    --out) out=${2:?}; shift 2 ;;
    --tether-mc) mc=${2:?}; shift 2 ;;
    --mintime) mintime=1; shift ;;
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
if [[ $mintime == 1 ]]; then
  for fig in 5 6 7; do
    for pct in 5 10; do
      src=examples/mc/fig${fig}_truth_${pct}pct_noise_mintime.toml
      grep -q '^law = 1 ' "$src" || { echo "findings.sh: error: $src has no 'law = 1' line" >&2; exit 1; }
      sed -e 's/^law = 1 .*/law = 0/' -e 's/^name = "\(.*\)-mintime"/name = "\1-eq13-best"/' "$src" \
        > "$out/fig${fig}_${pct}pct_eq13_best.toml"
      run "fig${fig}_${pct}pct_mintime" "$src"
      run "fig${fig}_${pct}pct_eq13_best" "$out/fig${fig}_${pct}pct_eq13_best.toml"
    done
  done
  wall=$(( $(date +%s) - t0 ))
  python3 examples/mc/findings_tables.py mintime "$out" "$runs" "$wall"
  exit 0
fi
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
python3 examples/mc/findings_tables.py default "$out" "$runs" "$wall" "${faults[@]}"
