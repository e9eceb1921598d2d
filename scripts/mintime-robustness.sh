#!/usr/bin/env bash
# scripts/mintime-robustness.sh -- the minimum-time law against a truth that differs from the
# controller's model: tether-sim maneuver --law mintime for the paper's three maneuvers with the
# truth changed by --set (tether length, resistivity and field each +-10 %, the corotating
# plasma, a tip mass). Prints a Markdown table: settle time (0.1 deg band) and final angle per
# case, and whether it settled within 0.1 deg in at most twice the nominal (no mismatch) time.
# Exit 1 when a case fails that goal.
#
#   scripts/mintime-robustness.sh [--build-dir DIR] [--hours H] [--set SECTION.KEY=VALUE]...
#
# Extra --set options apply to every run (e.g. controller.track_wi_rad_s=0 for the law without
# integral action, controller.track_scale_tol=0 for the law without the model correction).
# A few seconds: 27 runs of 6 h at 1 s steps.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${TETHER_BUILD_DIR:-build}
HOURS=6
EXTRA=()
die() { echo "mintime-robustness: error: $*" >&2; exit 2; }
while [[ $# -gt 0 ]]; do
  case $1 in
    --build-dir) [[ $# -ge 2 ]] || die "--build-dir needs a value"; BUILD_DIR=$2; shift 2 ;;
    --hours) [[ $# -ge 2 ]] || die "--hours needs a value"; HOURS=$2; shift 2 ;;
    --set) [[ $# -ge 2 && $2 == *=* ]] || die "--set needs SECTION.KEY=VALUE"; EXTRA+=(--set "$2"); shift 2 ;;
    -h|--help) sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) die "unknown option '$1'" ;;
  esac
done
SIM=$BUILD_DIR/sim/tether-sim
[[ -x $SIM ]] || die "$SIM not built (cmake --build $BUILD_DIR --target tether-sim)"
MANEUVERS=("-82.82 -14.08" "-176 -100" "-165.93 -14.08")
CASES=("" "tether.length_m=5500" "tether.length_m=4500" "tether.resistivity_ohm_m=3.014e-8"
       "tether.resistivity_ohm_m=2.466e-8" "field.dipole_moment_A_m2=8.5668e22"
       "field.dipole_moment_A_m2=7.0092e22" "field.corotating_plasma=1" "tether.tip_mass_kg=1")
run() {  # from to set... -> "settled settle_h final_deg saturated_s"
  local from=$1 to=$2; shift 2
  "$SIM" maneuver --from "$from" --to "$to" --law mintime --hours "$HOURS" --json "${EXTRA[@]}" "$@" |
    python3 -c 'import json,sys; d=json.load(sys.stdin); print(int(d["settled"]), d["settle_time_h"], d["final_theta_deg"], d["saturated_s"])'
}
declare -A NOMINAL
echo "| truth (\`--set\`) | -82.82 → -14.08 | -176 → -100 | -165.93 → -14.08 |"
echo "| --- | --- | --- | --- |"
fail=0
for c in "${CASES[@]}"; do
  row="| ${c:-none (model = truth)} |"
  for m in "${MANEUVERS[@]}"; do
    set -- $m
    args=()
    [[ -n $c ]] && args=(--set "$c")
    read -r settled settle_h final sat < <(run "$1" "$2" "${args[@]}")
    [[ -z $c ]] && NOMINAL[$m]=$settle_h
    verdict=$(python3 -c "import sys; s,h,n=int(sys.argv[1]),float(sys.argv[2]),float(sys.argv[3]); print('ok' if s and h <= 2*n else 'FAIL')" "$settled" "$settle_h" "${NOMINAL[$m]}")
    [[ $verdict == ok ]] || fail=1
    cell=$(printf '%.3f h, %.3f deg' "$settle_h" "$final")
    if [[ $sat != 0 && $sat != 0.0 ]]; then cell+=$(printf ', sat %.0f s' "$sat"); fi
    row+=" $cell, $verdict |"
  done
  echo "$row"
done
exit $fail
