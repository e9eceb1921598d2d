// The matplotlib script of `tether-mc plot` (run as python3 -c SCRIPT DIR OUT TARGET_DEG): reads
// DIR/runs.jsonl, DIR/summary.json and OUT/traces.csv (mc/plot.hpp) and writes
//   OUT/mc_settle_hist.png     settle_time_h of every run (ok / failed), p50/p90/p99 marked
//   OUT/mc_theta_envelope.png  theta2(t): min-max and 10-90 % bands of the sampled runs, the
//                              percentile runs dashed, the worst runs drawn, the target
#pragma once

namespace tether::mc {

inline constexpr const char* kPlotScript = R"PY(
import csv, json, math, os, sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

src, out, target_deg = sys.argv[1], sys.argv[2], float(sys.argv[3])
runs = [json.loads(l) for l in open(os.path.join(src, "runs.jsonl")) if l.strip()]
summ = json.load(open(os.path.join(src, "summary.json")))
if not runs:
    sys.exit("tether-mc plot: error: %s/runs.jsonl has no runs" % src)
name = summ.get("campaign", "?")

# ---- settle-time histogram
ok = [r["settle_time_h"] for r in runs if r["ok"]]
bad = [r["settle_time_h"] for r in runs if not r["ok"]]
fig, ax = plt.subplots(figsize=(8, 4.5))
allv = ok + bad
lo, hi = min(allv), max(allv)
if hi - lo < 1e-6:
    lo, hi = lo - 0.5, hi + 0.5
bins = [lo + (hi - lo) * i / 40 for i in range(41)]
ax.hist([ok, bad], bins=bins, stacked=True, color=["tab:blue", "tab:red"],
        label=["ok (%d)" % len(ok), "failed (%d)" % len(bad)])
m = summ.get("metrics", {}).get("settle_time_h", {})
for q, ls in (("p50", "-"), ("p90", "--"), ("p99", ":")):
    if q in m:
        ax.axvline(m[q], color="k", ls=ls, lw=0.9, label="%s %.2f h" % (q, m[q]))
ax.set_xlabel("settle time (h), within the settle tolerance of the target (never: the run's length)")
ax.set_ylabel("runs")
ax.set_title("%s: settle time of %d runs, ok %.4g %%" % (name, len(runs), 100.0 * len(ok) / len(runs)))
ax.legend(fontsize=8); ax.grid(alpha=0.3)
fig.tight_layout(); fig.savefig(os.path.join(out, "mc_settle_hist.png"), dpi=110); plt.close(fig)

# ---- theta2 envelope
traces, roles = {}, {}
with open(os.path.join(out, "traces.csv")) as f:
    for row in csv.DictReader(f):
        i = int(row["index"])
        traces.setdefault(i, ([], []))
        traces[i][0].append(float(row["t_h"])); traces[i][1].append(float(row["theta_deg"]))
        roles[i] = row["role"]
def broken(xs, ys):
    bx, by = [], []
    for k, (x, y) in enumerate(zip(xs, ys)):
        if k and abs(y - ys[k - 1]) > 180.0:
            bx.append(math.nan); by.append(math.nan)
        bx.append(x); by.append(y)
    return bx, by
fig, ax = plt.subplots(figsize=(8, 5))
n_env = len(traces)
length = min(len(v[0]) for v in traces.values())
t = next(iter(traces.values()))[0][:length]
cols = [[v[1][k] for v in traces.values()] for k in range(length)]
def pct(v, q):
    v = sorted(v); return v[min(len(v) - 1, max(0, int(math.ceil(q * len(v))) - 1))]
ax.fill_between(t, [min(c) for c in cols], [max(c) for c in cols], color="tab:blue", alpha=0.18,
                lw=0, label="min-max of %d re-run runs" % n_env)
ax.fill_between(t, [pct(c, 0.1) for c in cols], [pct(c, 0.9) for c in cols], color="tab:blue",
                alpha=0.35, lw=0, label="10-90 %")
by_index = {r["index"]: r for r in runs}
colors = iter(["tab:red", "tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:olive"])
for i, role in roles.items():
    if role in ("p50", "p90", "p99", "max"):
        x, y = broken(*traces[i])
        ax.plot(x, y, "k--" if role != "max" else "k:", lw=0.8,
                label="settle-time %s: run %d (%.2f h)" % (role, i, by_index[i]["settle_time_h"]))
for i, role in roles.items():
    if role == "worst":
        r = by_index[i]
        x, y = broken(*traces[i])
        ax.plot(x, y, color=next(colors, "tab:gray"), lw=1.1,
                label="worst: run %d, error %.3g deg%s" % (i, r["final_error_deg"],
                                                          "" if r["ok"] else " (" + r["reason"] + ")"))
ax.axhline(target_deg, color="k", lw=0.6, label="target %g deg" % target_deg)
ax.set_xlabel("time (h)"); ax.set_ylabel(r"$\theta_2$ (deg)")
ax.set_title("%s: $\\theta_2$ envelope and the worst runs" % name)
ax.legend(fontsize=7, loc="best"); ax.grid(alpha=0.3)
fig.tight_layout(); fig.savefig(os.path.join(out, "mc_theta_envelope.png"), dpi=110); plt.close(fig)
print("tether-mc plot: wrote mc_settle_hist.png, mc_theta_envelope.png to", out)
)PY";

}  // namespace tether::mc
