#!/usr/bin/env bash
# Bit-for-bit check of the Monte Carlo offline path against another build (e.g. main's): 24 runs
# of every examples/mc/*.toml with --threads 1, each as shipped and with estimator.enabled = 0;
# runs.jsonl, summary.json, junit.xml and meta.json must be byte-identical (exit 0), else exit 1
# with the differing files and, where runs.jsonl differs, the largest relative difference of
# settle_time_h and final_error_deg and the runs whose ok or reason changed (for a change that
# alters rounding on purpose). Not part of CI (1-6 minutes: 34 campaigns x 2 builds).
#   scripts/mc-same-as.sh BASE_BUILD_DIR [NEW_BUILD_DIR (default build)] [--runs N]
# Each build folder is brought up to date first (cmake --build DIR --target tether-mc) when it
# has a CMakeCache.txt; a folder holding only mc/tether-mc is used as it is.
set -euo pipefail
cd "$(dirname "$0")/.."
runs=24
pos=()
while [[ $# -gt 0 ]]; do
  case $1 in
    --runs) runs=${2:?--runs needs a value}; shift 2 ;;
    -h|--help) sed -n '2,10p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) echo "mc-same-as: error: unknown option $1" >&2; exit 2 ;;
    *) pos+=("$1"); shift ;;
  esac
done
[[ ${#pos[@]} -ge 1 && ${#pos[@]} -le 2 ]] || { echo "mc-same-as: error: usage: scripts/mc-same-as.sh BASE_BUILD_DIR [NEW_BUILD_DIR] [--runs N]" >&2; exit 2; }
[[ $runs =~ ^[1-9][0-9]*$ ]] || { echo "mc-same-as: error: --runs must be a positive integer" >&2; exit 2; }
base=${pos[0]} new=${pos[1]:-build}
export CCACHE_BASEDIR=${CCACHE_BASEDIR:-/work}
for d in "$base" "$new"; do
  [[ -d $d ]] || { echo "mc-same-as: error: $d: not a folder" >&2; exit 2; }
  if [[ -f $d/CMakeCache.txt ]]; then cmake --build "$d" -j2 --target tether-mc >/dev/null; fi
  [[ -x $d/mc/tether-mc ]] || { echo "mc-same-as: error: $d/mc/tether-mc: not found" >&2; exit 2; }
done
how_far() {  # BASE_RUNS NEW_RUNS NAME: how far two runs.jsonl are apart
  python3 - "$@" <<'PY' || true
import json, sys
a = [json.loads(l) for l in open(sys.argv[1])]
b = [json.loads(l) for l in open(sys.argv[2])]
if len(a) != len(b):
    print(f"mc-same-as: {sys.argv[3]}: {len(a)} runs against {len(b)}")
    sys.exit(0)
worst, moved = 0.0, []
for x, y in zip(a, b):
    if x["ok"] != y["ok"] or x["reason"] != y["reason"]:
        moved.append(x["index"])
    for k in ("settle_time_h", "final_error_deg"):
        u, v = x[k], y[k]
        if u is None or v is None:
            if u != v:
                moved.append(x["index"])
            continue
        worst = max(worst, abs(u - v) / max(abs(u), abs(v), 1e-300))
print(f"mc-same-as: {sys.argv[3]}: largest relative difference of settle_time_h / final_error_deg "
      f"{worst:.3g}; ok or reason changed in runs {sorted(set(moved))}")
PY
}
tmp=$(mktemp -d /tmp/mc-same-as.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
fail=0 n=0
for toml in examples/mc/*.toml; do
  name=$(basename "$toml" .toml)
  cp "$toml" "$tmp/$name.toml"
  # the same campaign with the estimator off (into its [params.estimator] table when it has one)
  if grep -q '^\[params\.estimator\]' "$toml"; then
    sed 's/^\[params\.estimator\]$/&\nenabled = 0/' "$toml" >"$tmp/$name-noest.toml"
  else
    { cat "$toml"; printf '\n[params.estimator]\nenabled = 0\n'; } >"$tmp/$name-noest.toml"
  fi
  for c in "$name" "$name-noest"; do
    for side in base new; do
      bin=$base/mc/tether-mc; [[ $side == new ]] && bin=$new/mc/tether-mc
      rc=0
      "$bin" run "$tmp/$c.toml" --runs "$runs" --threads 1 --quiet --out "$tmp/$c-$side" >"$tmp/$c-$side.stdout" 2>"$tmp/$c-$side.stderr" || rc=$?
      echo "$rc" >"$tmp/$c-$side.rc"
      # exit 2 = the campaign was refused: the check would compare nothing
      [[ $rc -ne 2 ]] || { echo "mc-same-as: error: $c ($side) refused: $(tail -1 "$tmp/$c-$side.stderr")" >&2; exit 1; }
    done
    for f in runs.jsonl summary.json junit.xml meta.json; do
      if ! cmp -s "$tmp/$c-base/$f" "$tmp/$c-new/$f"; then
        echo "mc-same-as: $c: $f differs" >&2; fail=1
        [[ $f == runs.jsonl ]] && how_far "$tmp/$c-base/$f" "$tmp/$c-new/$f" "$c" >&2
      fi
    done
    cmp -s "$tmp/$c-base.rc" "$tmp/$c-new.rc" || { echo "mc-same-as: $c: exit status differs" >&2; fail=1; }
    n=$((n + 1))
  done
done
if [[ $fail -eq 0 ]]; then
  echo "mc-same-as: $n campaigns x $runs runs: runs.jsonl, summary.json, junit.xml, meta.json byte-identical"
else
  exit 1
fi
