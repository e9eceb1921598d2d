#!/usr/bin/env bash
# scripts/figures.sh laws makes a non-empty PNG overlaying both laws and prints the side-by-side
# table: a row per maneuver, the minimum-time law faster than Eq. 13 in each.
#   figures_laws_png.sh REPO_ROOT BUILD_DIR WORK_DIR
set -euo pipefail
root=$1 build=$2 work=$3
rm -rf "$work"; mkdir -p "$work"
BUILD_DIR=$build FIG_DIR=$work "$root/scripts/figures.sh" laws > "$work/table.md"
png=$work/laws_overlay.png
[[ -s $png ]] || { echo "FAIL: $png missing or empty"; exit 1; }
size=$(stat -c %s "$png")
(( size > 20000 )) || { echo "FAIL: $png is only $size bytes"; exit 1; }
[[ $(head -c 8 "$png" | od -An -tx1 | tr -d ' \n') == 89504e470d0a1a0a ]] || { echo "FAIL: not a PNG"; exit 1; }
rows=$(grep -c '^| -[0-9]' "$work/table.md" || true)
[[ $rows == 3 ]] || { echo "FAIL: $rows table rows, expected 3"; cat "$work/table.md"; exit 1; }
/usr/bin/python3 - "$work/laws.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
assert sorted(d) == ["fig5", "fig6", "fig7"], sorted(d)
for k, s in d.items():
    e, m = s["eq13"], s["mintime"]
    assert e["law"] == "eq13" and m["law"] == "mintime", k
    assert e["settled"] and m["settled"], k
    assert m["settle_time_h"] < e["settle_time_h"], (k, m["settle_time_h"], e["settle_time_h"])
    assert 0.0 <= m["min_res_u_ohm"] and m["max_res_u_ohm"] <= 100000.0, k
PY
echo "ok: $png ($size bytes), 3 rows"
