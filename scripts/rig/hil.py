"""The summary of scripts/hil.sh: reads a finished run's files and prints what it did.

    python3 -m rig.hil --out DIR --bus BUS --from DEG --to DEG --wn W --zeta Z --wall-s S
                       (--lockstep | --time-scale X) [--plot] [--json]

Reads DIR/plant.csv (the plant's truth), DIR/controller.csv, DIR/plant.json and
DIR/controller.json. The settle time (the last sample farther than 0.1 deg from the target)
and the Res_u range (applied while the controller commands, open circuit excluded) are the
plant's (its JSON summary: settle_time_s, min_res_u_ohm, max_res_u_ohm), not recomputed here.
Prints the summary lines (stdout, or stderr with --json, whose last stdout line is one JSON
object) and, with --plot, writes DIR/maneuver.png when matplotlib is there.
"""
import math
import json
import os
import sys

from .angles import wrap_deg
from .cli import Parser
from .results import load_json, num, read_csv


def summarize(out, bus, frm, to, wn, zeta, wall_s, lockstep, time_scale, law="eq13"):
    """The summary dict of the run in folder out (the keys of scripts/hil.sh --json)."""
    plant = read_csv(os.path.join(out, "plant.csv"), complete_only=False)
    ctl_rows = read_csv(os.path.join(out, "controller.csv"), complete_only=False)
    pj = load_json(os.path.join(out, "plant.json")) or {}
    cj = load_json(os.path.join(out, "controller.json")) or {}
    t = [num(r["t_s"]) for r in plant]
    th = [wrap_deg(num(r["theta_deg"])) for r in plant]
    end_s = t[-1] if t else pj.get("sim_time_s")
    last_out = pj.get("settle_time_s")
    # settled: the last sample outside the band came before the end of the run
    settle_h = last_out / 3600.0 if last_out is not None and end_s is not None and last_out < end_s else None
    slips = cj.get("cycle_slips", pj.get("cycle_slips"))
    return {
        "settle_time_h": settle_h, "settled": settle_h is not None,
        "final_theta_deg": th[-1] if th else None,
        "final_error_deg": wrap_deg(th[-1] - to) if th else None,
        "min_res_u_ohm": pj.get("min_res_u_ohm"), "max_res_u_ohm": pj.get("max_res_u_ohm"),
        "cycle_slips": slips, "bus": bus, "wall_s": wall_s,
        "mode": "lockstep" if lockstep else "realtime",
        "time_scale": None if lockstep else time_scale,
        "from_deg": frm, "to_deg": to, "wn_rad_s": wn, "zeta": zeta,
        "sim_time_h": t[-1] / 3600.0 if t else 0.0, "plant_rows": len(plant), "controller_rows": len(ctl_rows),
        "frames_rejected_by_plant": pj.get("frames_rejected"),
        "samples_skipped": pj.get("samples_skipped"),
        "controller_final_mode": pj.get("controller_mode"),
        "out_dir": out, "plant_csv": os.path.join(out, "plant.csv"),
        "controller_csv": os.path.join(out, "controller.csv"),
        "bus_log": os.path.join(out, "bus.log"), "plot": None,
        "physics": pj.get("physics"), "model_mismatch": pj.get("model_mismatch"),
        "law": law, "saturated_s": cj.get("saturated_s"), "mintime_plans": cj.get("mintime_plans"),
        "worst_exec_us": cj.get("worst_exec_us"),
        # tether-fw's minimum-time model correction and, in real time, the sample's age (None
        # when tether-fw did not write them)
        "ed_scale_corrections": cj.get("ed_scale_corrections"), "ed_scale": cj.get("ed_scale"),
        "ed_scale_estimate": cj.get("ed_scale_estimate"), "sample_age_s": cj.get("sample_age_s"),
    }


def plot(summary):
    """Writes maneuver.png beside the CSVs; its path, or None (with the reason on stderr)."""
    out, to = summary["out_dir"], summary["to_deg"]
    plant = read_csv(summary["plant_csv"], complete_only=False)
    if not plant:
        return None
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except Exception as e:  # no matplotlib: say so, keep the rest
        print(f"hil: no plot ({e})", file=sys.stderr)
        return None
    try:
        t_h = [num(r["t_s"]) / 3600.0 for r in plant]
        th = [wrap_deg(num(r["theta_deg"])) for r in plant]
        res = [num(r["res_applied_ohm"]) if r["open_circuit"] != "1" else math.nan for r in plant]
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        a1.plot(t_h, th, label="theta2 (plant truth)")
        a1.axhline(to, color="gray", ls="--", lw=0.8, label="target")
        a1.set_ylabel("theta2 [deg]"); a1.legend(loc="best"); a1.grid(True, lw=0.3)
        a2.plot(t_h, res, color="C1", label="Res_u applied")
        a2.set_ylabel("Res_u [Ohm]"); a2.set_xlabel("simulation time [h]"); a2.grid(True, lw=0.3)
        a1.set_title(f"{summary['from_deg']} -> {to} deg, zeta {summary['zeta']}, wn {summary['wn_rad_s']} rad/s, "
                     f"{summary['mode']}, bus {summary['bus']}")
        fig.tight_layout()
        png = os.path.join(out, "maneuver.png")
        fig.savefig(png, dpi=110)
        return png
    except Exception as e:
        print(f"hil: no plot ({e})", file=sys.stderr)
        return None


def summary_lines(s):
    def f(x, spec):
        return "n/a" if x is None else format(x, spec)
    settle = s["settle_time_h"]
    return [
        "hil: summary",
        f"  settle time (within 0.1 deg of {s['to_deg']} deg): " + (f"{settle:.2f} h" if settle is not None else "not settled"),
        f"  final theta2 {f(s['final_theta_deg'], '.4f')} deg, error {f(s['final_error_deg'], '+.4f')} deg after {s['sim_time_h']:.2f} h",
        f"  Res_u range {f(s['min_res_u_ohm'], '.1f')} .. {f(s['max_res_u_ohm'], '.1f')} Ohm",
        f"  cycle slips {s['cycle_slips']}, frames rejected by the plant {s['frames_rejected_by_plant']}, wall time {s['wall_s']:.1f} s",
        "  truth plant effects: " + (", ".join(s["physics"]) if s["physics"] else
                                     "none (the paper's physics)" if s["physics"] is not None else "n/a"),
        "  model/truth mismatch: " + ("; ".join(f"{k} truth {v['truth']:g}, model {v['model']:g}"
                                                for k, v in s["model_mismatch"].items())
                                      if s["model_mismatch"] else
                                      "none (the controller's model is the truth)"
                                      if s["model_mismatch"] is not None else "n/a"),
        f"  plant CSV      {s['plant_csv']}",
        f"  controller CSV {s['controller_csv']}",
        f"  bus log        {s['bus_log']}",
        f"  plot           {s['plot'] or 'none'}",
    ]


def main(argv=None):
    ap = Parser("hil", prog="python3 -m rig.hil", description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--bus", required=True)
    ap.add_argument("--from", dest="frm", type=float, required=True)
    ap.add_argument("--to", type=float, required=True)
    ap.add_argument("--wn", type=float, required=True)
    ap.add_argument("--zeta", type=float, required=True)
    ap.add_argument("--wall-s", type=float, required=True)
    ap.add_argument("--law", choices=["eq13", "mintime"], default="eq13")
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--lockstep", action="store_true")
    g.add_argument("--time-scale", type=float)
    ap.add_argument("--plot", action="store_true")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    s = summarize(a.out, a.bus, a.frm, a.to, a.wn, a.zeta, a.wall_s, a.lockstep, a.time_scale, a.law)
    if a.plot:
        s["plot"] = plot(s)
    print("\n".join(summary_lines(s)), file=sys.stderr if a.json else sys.stdout)
    if a.json:
        print(json.dumps(s))
    return 0


if __name__ == "__main__":
    sys.exit(main())
