#!/usr/bin/env bash
# Renders PNGs like the paper's Figs. 3-7 from tether-sim's CSVs into docs/figures/:
#   fig3_phase.png      phase portrait theta2-dot vs theta2 at Res_u = 545.8 Ohm, with the
#                       equilibria and the start of the Fig. 4 trajectory
#   fig4_natural.png    natural damping -82.6 -> -14.07 deg over 400 days (Res_u 101.2 -> 545.8)
#   fig5_maneuver.png   Eq. 13, wn = 1.7e-4, zeta = 1, -165.93 -> -14.08 deg
#   fig6_maneuver.png   Eq. 13, wn = 1.7e-4, zeta = 1, -82.82 -> -14.08 deg
#   fig7_maneuver.png   Eq. 13, wn = 1e-3,   zeta = 1, -176 -> -100 deg
# Figs. 5-7: a) theta2(t); b) Res_u(t) as commanded (clamped to the actuator), Eq. 13 unclamped,
# and the paper's approximation term1/term4 - Res_i beside it.
# Also writes each run's --json summary (figN.json) next to the PNGs.
#
# Usage: scripts/figures.sh            (BUILD_DIR=build by default; (re)builds tether-sim there)
#        scripts/figures.sh laws       only laws_overlay.png: both laws (Eq. 13 and the
#                                      minimum-time law, tether-sim maneuver --law) for the paper's
#                                      three maneuvers, theta2 and Res_u against time (log time
#                                      axis), and prints the side-by-side Markdown table (the
#                                      paper's and the independent reference's numbers beside);
#                                      laws.json holds both runs' summaries
#        BUILD_DIR=build-sim FIG_DIR=/tmp/figs scripts/figures.sh
# Needs Debian's python3-matplotlib (scripts/setup.sh installs it); uses /usr/bin/python3 so
# that a pyenv python3 on PATH without matplotlib is not picked up.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
FIG_DIR=${FIG_DIR:-docs/figures}
PY=${PYTHON:-/usr/bin/python3}
SIM=$BUILD_DIR/sim/tether-sim

die() { echo "figures.sh: error: $*" >&2; exit 1; }

if [[ ! -f $BUILD_DIR/CMakeCache.txt ]]; then
  echo "figures.sh: configuring $BUILD_DIR" >&2
  cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
fi
# Incremental: a no-op when tether-sim is up to date, so figures never come from a stale binary.
cmake --build "$BUILD_DIR" --target tether-sim -j"${JOBS:-2}" >/dev/null ||
  die "building tether-sim in $BUILD_DIR failed"
[[ -x $SIM ]] || die "$SIM missing after the build"
[[ -x $PY ]] || die "$PY not found (install python3 and python3-matplotlib: scripts/setup.sh)"
"$PY" -c 'import matplotlib' 2>/dev/null ||
  die "$PY has no matplotlib (install python3-matplotlib: scripts/setup.sh)"

DATA=$(mktemp -d)
trap 'rm -rf "$DATA"' EXIT
mkdir -p "$FIG_DIR"

run() {  # name, tether-sim args...
  local name=$1; shift
  "$SIM" "$@" --csv "$DATA/$name.csv" --json > "$DATA/$name.json" ||
    die "tether-sim $* failed"
  # the summary without the temporary CSV path
  "$PY" -c 'import json,sys; d=json.load(open(sys.argv[1])); d.pop("csv",None); print(json.dumps(d))' \
    "$DATA/$name.json" > "$FIG_DIR/$name.json"
}

if [[ ${1:-} == laws ]]; then
  # maneuver: from to wn hours (Eq. 13's gains as in Figs. 5-7; the minimum-time law ignores wn)
  LAWS_CASES=("fig5 -165.93 -14.08 1.7e-4" "fig6 -82.82 -14.08 1.7e-4" "fig7 -176 -100 1e-3")
  for c in "${LAWS_CASES[@]}"; do
    set -- $c
    run "laws_$1_eq13" maneuver --from "$2" --to "$3" --wn "$4" --zeta 1 --hours 25 --sample-every 10
    run "laws_$1_mintime" maneuver --from "$2" --to "$3" --law mintime --hours 3 --sample-every 1
  done
  MPLBACKEND=Agg "$PY" - "$DATA" "$FIG_DIR" <<'PYEOF'
import csv, json, os, sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

data, out = sys.argv[1], sys.argv[2]
cases = [("fig6", "-82.82 → -14.08 (Fig. 6)", "within 25 h", "14.4 h"),
         ("fig7", "-176 → -100 (Fig. 7)", "less than 3 h", "2.5 h"),
         ("fig5", "-165.93 → -14.08 (Fig. 5)", "not given", "15.8 h")]

def load(name):
    with open(os.path.join(data, name + ".csv")) as f:
        rows = list(csv.DictReader(f))
    t = [float(r["t_h"]) for r in rows]
    th = [float(r["theta_deg"]) for r in rows]
    ru = [float(r["res_u_ohm"]) for r in rows]
    return t, th, ru

def summ(name):
    with open(os.path.join(data, name + ".json")) as f:
        return json.load(f)

fig, ax = plt.subplots(2, 3, figsize=(15, 7.5), sharex="col")
summaries = {}
print("| maneuver | paper | independent reference (Eq. 13) | eq13: within 0.1 deg | eq13: Res_u | "
      "mintime: within 0.1 deg | mintime: Res_u | speed-up |")
print("| --- | --- | --- | --- | --- | --- | --- | --- |")
for col, (key, title, paper, ref) in enumerate(cases):
    s = {law: summ(f"laws_{key}_{law}") for law in ("eq13", "mintime")}
    summaries[key] = s
    for law, style in (("eq13", dict(color="tab:blue", lw=1.2)), ("mintime", dict(color="tab:red", lw=1.2))):
        t, th, ru = load(f"laws_{key}_{law}")
        pts = [(a, b, c) for a, b, c in zip(t, th, ru) if a > 0]
        label = f"{law}: {s[law]['settle_time_h']:.3f} h"
        ax[0][col].plot([p[0] for p in pts], [p[1] for p in pts], label=label, **style)
        ax[1][col].plot([p[0] for p in pts], [p[2] for p in pts], label=law, **style)
    ax[0][col].axhline(s["eq13"]["to_deg"], color="0.5", ls=":", lw=0.8)
    ax[0][col].set_title(title)
    ax[0][col].legend(loc="best", fontsize=8)
    ax[1][col].set_yscale("symlog", linthresh=1.0)
    ax[1][col].set_ylim(bottom=0.0)
    ax[1][col].set_xscale("log")
    ax[1][col].set_xlabel("t (h, log scale)")
    ax[1][col].legend(loc="best", fontsize=8)
    e, m = s["eq13"], s["mintime"]
    print(f"| {title} | {paper} | {ref} | {e['settle_time_h']:.3f} h | {e['min_res_u_ohm']:.1f} … "
          f"{e['max_res_u_ohm']:.1f} Ω | **{m['settle_time_h']:.3f} h** | {m['min_res_u_ohm']:.2f} … "
          f"{m['max_res_u_ohm']:.1f} Ω | ×{e['settle_time_h'] / m['settle_time_h']:.1f} |")
ax[0][0].set_ylabel("theta2 (deg)")
ax[1][0].set_ylabel("Res_u commanded (Ω, symlog)")
fig.suptitle("Eq. 13 (paper's gains) and the minimum-time law (authority 0.9), tether-sim maneuver, dt 1 s")
fig.tight_layout()
fig.savefig(os.path.join(out, "laws_overlay.png"), dpi=110)
with open(os.path.join(out, "laws.json"), "w") as f:
    json.dump(summaries, f)
    f.write("\n")
PYEOF
  for f in "$FIG_DIR"/laws_fig*_*.json; do rm -f "$f"; done
  echo "figures.sh: wrote $FIG_DIR/laws_overlay.png and $FIG_DIR/laws.json" >&2
  exit 0
fi
[[ $# -eq 0 ]] || die "unknown argument '$1' (no argument: every figure; laws: the two laws)"

run fig3 phase --res-u 545.8 --hours 3 --dt 10 --sample-every 30
run fig4 natural --res-u 545.8 --days 400 --sample-every 120
run fig5 maneuver --from -165.93 --to -14.08 --wn 1.7e-4 --zeta 1 --hours 25 --sample-every 1
run fig6 maneuver --from -82.82 --to -14.08 --wn 1.7e-4 --zeta 1 --hours 25 --sample-every 10
run fig7 maneuver --from -176 --to -100 --wn 1e-3 --zeta 1 --hours 6 --sample-every 5
RES_I=$("$SIM" params --json | "$PY" -c 'import json,sys; print(json.load(sys.stdin)["derived"]["res_i_ohm"])')

MPLBACKEND=Agg "$PY" - "$DATA" "$FIG_DIR" "$RES_I" <<'PYEOF'
import csv, json, math, os, sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

data, out, res_i = sys.argv[1], sys.argv[2], float(sys.argv[3])

def load(name):
    with open(os.path.join(data, name + ".csv")) as f:
        rows = list(csv.DictReader(f))
    cols = {k: [] for k in rows[0]}
    for r in rows:
        for k, v in r.items():
            try:
                cols[k].append(float(v))
            except ValueError:
                cols[k].append(v)
    return cols

def summary(name):
    with open(os.path.join(data, name + ".json")) as f:
        return json.load(f)

def broken(xs, ys, jump=180.0):
    """Insert NaN where a wrapped angle jumps, so lines do not cross the plot."""
    bx, by = [], []
    for i, (x, y) in enumerate(zip(xs, ys)):
        if i and abs(x - xs[i - 1]) > jump:
            bx.append(math.nan); by.append(math.nan)
        bx.append(x); by.append(y)
    return bx, by

def save(fig, name):
    fig.tight_layout()
    fig.savefig(os.path.join(out, name), dpi=110)
    plt.close(fig)

# ---- Fig. 3: phase portrait at 545.8 Ohm
ph, s3 = load("fig3"), summary("fig3")
nat = load("fig4")
omega = s3["omega_rad_s"]
fig, ax = plt.subplots(figsize=(8, 5.5))
traj = ph["traj"]
start = 0
for i in range(1, len(traj) + 1):
    if i == len(traj) or traj[i] != traj[start]:
        x, y = broken(ph["theta_deg"][start:i], ph["rate_rad_s"][start:i])
        ax.plot(x, [v * 1e3 if v == v else v for v in y], color="0.55", lw=0.6)
        start = i
n_first = sum(1 for t in nat["t_s"] if t <= 2 * 86400)
x, y = broken(nat["theta_deg"][:n_first], nat["rate_rad_s"][:n_first])
ax.plot(x, [v * 1e3 if v == v else v for v in y], color="tab:red", lw=1.0,
        label="Fig. 4 run, first 2 days (start %.2f deg)" % nat["theta_deg"][0])
for e in s3["equilibria"]:
    ax.plot(e["theta_deg"], 0, "o", ms=8, color="k" if e["stable"] else "w", mec="k",
            label=None)
ax.plot([], [], "ko", label="stable equilibrium"); ax.plot([], [], "o", color="w", mec="k", label="unstable equilibrium")
ax.set_xlim(-180, 180)
ax.set_xlabel(r"$\theta_2$ (deg)"); ax.set_ylabel(r"$\dot\theta_2$ (mrad/s)")
ax.set_title(r"Fig. 3: phase plot, Res$_u$ = 545.8 $\Omega$ (trajectories of %g h)" % s3["hours"])
ax.legend(loc="upper right", fontsize=8); ax.grid(alpha=0.3)
save(fig, "fig3_phase.png")

# ---- Fig. 4: natural damping over 400 days
s4 = summary("fig4")
fig, ax = plt.subplots(figsize=(8, 4.5))
days = [t / 86400 for t in nat["t_s"]]
ax.plot(days, nat["theta_deg"], lw=0.3, color="tab:blue")
ax.axhline(s4["target_theta_deg"], color="k", ls="--", lw=0.8,
           label="target equilibrium %.2f deg" % s4["target_theta_deg"])
ax.axvline(s4["last_above_5deg_days"], color="tab:orange", ls=":", lw=1,
           label="last error > 5 deg: %.0f d" % s4["last_above_5deg_days"])
ax.set_xlabel("time (days)"); ax.set_ylabel(r"$\theta_2$ (deg)")
ax.set_title(r"Fig. 4: natural damping, %.2f $\to$ %.2f deg (Res$_u$ 101.2 $\to$ 545.8 $\Omega$)"
             % (s4["from_deg"], s4["target_theta_deg"]))
ax.set_xlim(0, s4["days"]); ax.legend(loc="lower right", fontsize=8); ax.grid(alpha=0.3)
save(fig, "fig4_natural.png")

# ---- Figs. 5-7: maneuvers
def maneuver_fig(name, png, title):
    m, s = load(name), summary(name)
    t_h = m["t_h"]
    fig, (a, b) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    a.plot(t_h, m["theta_deg"], color="tab:blue")
    a.axhline(s["to_deg"], color="k", ls="--", lw=0.8, label=r"$\theta_{2f}$ = %g deg" % s["to_deg"])
    if s["settled"]:
        a.axvline(s["settle_time_h"], color="tab:green", ls=":",
                  label="within 0.1 deg after %.2f h" % s["settle_time_h"])
    a.set_ylabel(r"a) $\theta_2$ (deg)"); a.legend(fontsize=8); a.grid(alpha=0.3)
    a.set_title(title, fontsize=10)
    approx = m["approx_res_u_ohm"]
    b.plot(t_h, m["res_u_ohm"], color="tab:blue", lw=1.6, label=r"Res$_u$ commanded (clamped to [0, max])")
    b.plot(t_h, approx, color="tab:orange", ls="--", lw=1.2, label=r"term1/term4 $-$ Res$_i$")
    if not s["res_u_in_range"]:
        b.plot(t_h, m["res_u_unclamped_ohm"], color="tab:red", lw=0.8, ls=":",
               label=r"Eq. 13 unclamped (min %.0f $\Omega$)" % s["min_res_u_unclamped_ohm"])
        b.axhline(0, color="k", lw=0.6)
    # y range: the commanded curve's steady range; spikes near theta2 = -90 deg are clipped
    steady = sorted(v for v in m["res_u_ohm"] if v == v)
    hi = steady[int(0.99 * (len(steady) - 1))]
    lo = min(0.0, s["min_res_u_unclamped_ohm"]) if not s["res_u_in_range"] else steady[0]
    span = hi - lo
    b.set_ylim(max(lo - 0.1 * span, -1.5 * hi), hi + 0.15 * span)
    b.set_xlabel("time (h)"); b.set_ylabel(r"b) Res$_u$ ($\Omega$)")
    b.legend(fontsize=8, loc="lower right"); b.grid(alpha=0.3)
    b.set_xlim(0, s["hours"])
    save(fig, png)

maneuver_fig("fig5", "fig5_maneuver.png",
             r"Fig. 5: critically damped, $w_n$ = 1.7e-4, $-165.93 \to -14.08$ deg" "\n"
             r"(Eq. 13 asks for Res$_u$ < 0 where $\theta_2$ crosses $-90$ deg: clamped at 0)")
maneuver_fig("fig6", "fig6_maneuver.png",
             r"Fig. 6: critically damped, $w_n$ = 1.7e-4, $-82.82 \to -14.08$ deg")
maneuver_fig("fig7", "fig7_maneuver.png",
             r"Fig. 7: critically damped, $w_n$ = 1e-3, $-176 \to -100$ deg")
print("figures.sh: wrote", ", ".join(sorted(f for f in os.listdir(out) if f.endswith(".png"))), "to", out)
PYEOF
