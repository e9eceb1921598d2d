#!/usr/bin/env python3
"""The Markdown tables of examples/mc/findings.sh from its campaign folders (summary.json each).

  findings_tables.py mintime OUT RUNS WALL_S          the minimum-time law beside the paper's law
  findings_tables.py default OUT RUNS WALL_S FAULT..  the dispersion campaigns and the faults
                                                      (each FAULT "kind value")
"""
import json
import os
import sys


def summary(out, folder):
    with open(os.path.join(out, folder, "summary.json")) as fh:
        return json.load(fh)


def num(v, n=2):
    """A whole number without decimals, else n decimals."""
    return ("%d" % round(v)) if abs(v - round(v)) < 1e-9 else ("%.*f" % (n, v))


def dispersion_table(out, title, rows, settle, error):
    """One row a campaign, rows (label, folder); settle and error format the settle time (h) and
    the final error (deg) percentiles."""
    print("| %s | runs | ok | ok fraction [95 %% Wilson] | settle p50 / p90 / p99 (h) | Res_u range (Ω) | saturated p50 / max (s) | final error p50 / p90 (deg) | SAFE p90 (s) |" % title)
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for label, folder in rows:
        j = summary(out, folder); m = j["metrics"]; w = j["ok_fraction_wilson95"]
        st, fe = m["settle_time_h"], m["final_error_deg"]
        print("| %s | %d | %d | %.3f [%.3f, %.3f] | %s / %s / %s | %s … %s | %s / %s | %s / %s | %s |" % (
            label, j["runs"], j["ok"], j["ok_fraction"], w[0], w[1], settle(st["p50"]), settle(st["p90"]), settle(st["p99"]),
            num(m["min_res_u_ohm"]["min"], 1), num(m["max_res_u_ohm"]["max"], 1),
            num(m["saturated_s"]["p50"]), num(m["saturated_s"]["max"]), error(fe["p50"]), error(fe["p90"]), num(m["safe_s"]["p90"])))


def mintime_table(out, runs, wall):
    rows = [("Fig. %d, %d %%, %s" % (fig, pct, law), "fig%d_%dpct_%s" % (fig, pct, d))
            for fig in (5, 6, 7) for pct in (5, 10) for law, d in (("mintime", "mintime"), ("eq13", "eq13_best"))]
    dispersion_table(out, "maneuver, law (`*_truth_{5,10}pct_noise_mintime.toml`; eq13: its `law = 0`)", rows,
                     lambda v: "%.3f" % v, lambda v: "%.4f" % v)
    print()
    print("findings.sh: 12 campaigns of %d runs in %d s wall" % (runs, wall))


def default_tables(out, runs, wall, faults):
    rows = [("Fig. %d, %d %%" % (fig, pct), "fig%d_%dpct" % (fig, pct)) for fig in (5, 6, 7) for pct in (5, 10)]
    dispersion_table(out, "maneuver (`*_truth_{5,10}pct_noise.toml`)", rows, num, lambda v: "%.1f" % v)
    print()
    print("| fault | runs | ok | ok fraction [95 % Wilson] | settle p50 / p90 / p99 (h) | final error p50 / max (deg) | SAFE p50 / max (s) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for fv in faults:
        kind, value = fv.split()
        j = summary(out, "fault-" + kind); m = j["metrics"]; w = j["ok_fraction_wilson95"]
        st, fe = m["settle_time_h"], m["final_error_deg"]
        label = kind + ("" if value == "0" else " " + value)
        print("| %s | %d | %d | %.3f [%.3f, %.3f] | %s / %s / %s | %.3f / %.2f | %s / %s |" % (
            label, j["runs"], j["ok"], j["ok_fraction"], w[0], w[1], num(st["p50"]), num(st["p90"]), num(st["p99"]),
            fe["p50"], fe["max"], num(m["safe_s"]["p50"]), num(m["safe_s"]["max"])))
    print()
    print("findings.sh: %d campaigns of %d runs in %d s wall" % (6 + len(faults), runs, wall))


def main(argv):
    if len(argv) < 5 or argv[1] not in ("mintime", "default"):
        print("findings_tables.py: error: usage: findings_tables.py mintime|default OUT RUNS WALL_S [FAULT...]",
              file=sys.stderr)
        return 2
    out, runs, wall = argv[2], int(argv[3]), int(argv[4])
    if argv[1] == "mintime":
        mintime_table(out, runs, wall)
    else:
        default_tables(out, runs, wall, argv[5:])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
