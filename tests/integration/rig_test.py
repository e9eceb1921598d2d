#!/usr/bin/env python3
"""Integration tests of the rig: the real tether-plant and tether-fw processes over a real bus.

    rig_test.py SCENARIO --plant P --fw F --cmd C --sim S [--bus unix|vcan]

Each scenario starts the processes, drives them (signals, tether-cmd), and checks the plant's
truth CSV against `tether-sim maneuver` (the same fixed-step RK4 and zero-order-hold law
without CAN) and the summaries. Exit 0 = pass; anything else prints why and exits 1.
Tolerances (degrees of theta2, over the whole compared trajectory):
  lockstep:  1e-3 deg after the controller's lead-in (see lead_in) (frames quantize theta to 1e-7 rad, rate to 1e-9 rad/s, Res_u to 1e-3 Ohm)
  real time (10 s period, compared from the controller's first setpoint): 0.1 deg on the final
             angle, 15% on the time to settle within 0.5 deg, 0.5 deg on the path (5 deg when a
             process is frozen for 0.3 s = 540 s of held setpoint) (the controller may act on a sample one period old, a loaded host
             or a frozen process delays samples and the last setpoint is held meanwhile)
"""
import argparse
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts"))
from rig.angles import wrap_deg as wrap  # noqa: E402
from rig.procs import Launcher, terminate_on_sigterm  # noqa: E402
from rig.results import read_csv  # noqa: E402

FAILS = []
RIGS = []   # every Rig started: main() stops their processes on every exit path


def check(cond, what):
    print(("  ok   " if cond else "  FAIL ") + what, flush=True)
    if not cond:
        FAILS.append(what)


def load_csv(path):
    return read_csv(path, complete_only=False)


class Rig:
    def __init__(self, args, name, lockstep, scale=1.0, frm=-82.82, to=-14.08, wn=1.7e-4,
                 zeta=1.0, hours=1.0, extra_fw=(), period_s=None):
        self.a = args
        self.dir = tempfile.mkdtemp(prefix=f"rig-{name}-")
        self.bus = "vcan0" if args.bus == "vcan" else f"unix:it-{os.getpid()}-{name}"
        self.lockstep, self.scale = lockstep, scale
        self.frm, self.to, self.wn, self.zeta = frm, to, wn, zeta
        self.duration = hours * 3600.0
        self.extra_fw = list(extra_fw)
        # control and sensor period (simulation seconds); None: the defaults (1 s)
        self.period = [] if period_s is None else [
            "--set", f"controller.period_s={period_s}", "--set", f"sensor.period_s={period_s}"]
        self.plant = self.fw = None
        self.fw_runs = 0
        self.procs = Launcher()
        RIGS.append(self)

    def timing(self):
        return ["--lockstep"] if self.lockstep else ["--time-scale", str(self.scale)]

    def path(self, f):
        return os.path.join(self.dir, f)

    def start_plant(self):
        cmd = [self.a.plant, "--bus", self.bus, *self.timing(), "--from", str(self.frm),
               "--duration-s", str(self.duration), "--csv", self.path("plant.csv"),
               "--bus-log", self.path("bus.log"), "--json-summary", self.path("plant.json"),
               "--log-level", "warn", *self.period]
        self.plant = self.procs.start("plant", cmd, stdout=self.path("plant.out"),
                                      stderr=self.path("plant.err"))

    def start_fw(self):
        self.fw_runs += 1
        n = self.fw_runs
        cmd = [self.a.fw, "--bus", self.bus, *self.timing(), "--target", str(self.to),
               "--wn", str(self.wn), "--zeta", str(self.zeta), "--mode", "maneuver",
               "--duration-s", str(self.duration), "--csv", self.path(f"controller{n}.csv"),
               "--json-summary", self.path(f"controller{n}.json"), "--log-level", "warn",
               *self.period, *self.extra_fw]
        self.fw = self.procs.start("fw", cmd, stdout=self.path(f"controller{n}.out"),
                                   stderr=self.path(f"controller{n}.err"))

    def start(self):
        self.start_plant()
        time.sleep(0.05)
        self.start_fw()

    def wait(self, timeout_s):
        end = time.monotonic() + timeout_s
        rcs = {}
        for name in ("plant", "fw"):
            rcs[name] = self.procs.wait(name, max(0.1, end - time.monotonic()))
        self.kill()
        return rcs

    def kill(self):
        """Stops what still runs: SIGCONT, SIGTERM, SIGKILL after 3 s."""
        self.procs.stop(["fw", "plant"], sig=signal.SIGTERM, timeout_s=3)

    def tail(self):
        out = []
        for f in sorted(os.listdir(self.dir)):
            if f.endswith(".err") or f.endswith(".out"):
                with open(self.path(f), errors="replace") as fh:
                    lines = fh.read().splitlines()[-4:]
                out += [f"    {f}: {l}" for l in lines]
        return "\n".join(out)

    def plant_rows(self):
        return load_csv(self.path("plant.csv"))

    def plant_json(self):
        with open(self.path("plant.json")) as f:
            return json.load(f)


def sim_trajectory(args, frm, to, wn, zeta, hours, workdir, dt=1.0):
    out = os.path.join(workdir, "sim.csv")
    r = subprocess.run([args.sim, "maneuver", "--from", str(frm), "--to", str(to), "--wn", str(wn),
                        "--zeta", str(zeta), "--hours", str(hours), "--dt", str(dt),
                        "--sample-every", "0", "--csv", out, "--json"],
                       capture_output=True, text=True, timeout=120)
    if r.returncode != 0:
        raise SystemExit(f"tether-sim maneuver failed ({r.returncode}): {r.stderr.strip()}")
    rows = load_csv(out)
    traj = {round(float(x["t_s"])): float(x["theta_deg"]) for x in rows}
    res = {round(float(x["t_s"])): float(x["res_u_ohm"]) for x in rows}
    return traj, res, json.loads(r.stdout.strip().splitlines()[-1])


def lead_in(rows):
    """Steps before the controller's first setpoint took effect (it leaves BOOT/STANDBY on its
    first valid sample). The plant holds the equilibrium resistance of --from meanwhile, so the
    tether stays at rest and, the circular orbit being autonomous, the rig's trajectory is
    tether-sim's delayed by that many steps."""
    r0 = rows[0]["res_applied_ohm"]
    for k in range(1, len(rows)):
        if rows[k]["res_applied_ohm"] != r0:
            return round(float(rows[k - 1]["t_s"]))  # simulation seconds
    return 0


def compare(rows, traj, what, shift=0):
    worst, worst_t, n = 0.0, None, 0
    for r in rows:
        t = round(float(r["t_s"])) - shift
        if t in traj:
            d = abs(wrap(float(r["theta_deg"]) - traj[t]))
            n += 1
            if d > worst:
                worst, worst_t = d, t
    print(f"  {what}: {n} samples compared, max |dtheta| = {worst:.3g} deg at t = {worst_t} s",
          flush=True)
    return worst, n


def common_checks(rig, rcs, expect_end=True):
    check(rcs.get("plant") == 0, f"tether-plant exit status 0 (got {rcs.get('plant')})")
    check(rcs.get("fw") == 0, f"tether-fw exit status 0 (got {rcs.get('fw')})")
    rows = rig.plant_rows()
    if expect_end:
        check(rows and abs(float(rows[-1]["t_s"]) - rig.duration) < 1e-6,
              f"plant CSV ends at the duration {rig.duration} s (last t = {rows[-1]['t_s'] if rows else None})")
    samples = [int(r["sample"]) for r in rows]
    check(samples == list(range(len(samples))), "plant CSV has every sample exactly once, in order")
    res = [float(r["res_applied_ohm"]) for r in rows if r["open_circuit"] == "0"]
    check(all(0.0 <= x <= 100000.0 and math.isfinite(x) for x in res),
          "every applied resistance finite and in [0, res_u_max]")
    return rows


# ------------------------------------------------------------------------------- scenarios
def lockstep_matches_sim(a, hours=3.0, name="lockstep", disturb=None):
    rig = Rig(a, name, lockstep=True, hours=hours)
    traj, _, sj = sim_trajectory(a, rig.frm, rig.to, rig.wn, rig.zeta, hours, rig.dir)
    rig.start()
    if disturb:
        disturb(rig)
    rcs = rig.wait(60)
    print(rig.tail())
    rows = common_checks(rig, rcs)
    shift = lead_in(rows)
    rest = max(abs(float(r["theta_deg"]) - rig.frm) for r in rows[:shift + 1])
    check(shift <= 5 and rest < 1e-5,
          f"controller took over after {shift} step(s), tether at rest until then ({rest:.2g} deg)")
    worst, n = compare(rows, traj, f"lockstep vs tether-sim (delayed {shift} steps)", shift)
    check(n >= int(hours * 3600) - 1 - shift, f"compared every step ({n})")
    check(worst < 1e-3, f"lockstep trajectory equals tether-sim within 1e-3 deg (max {worst:.3g})")
    moved = abs(float(rows[-1]["theta_deg"]) - rig.frm)
    check(moved > 10.0, f"the tether actually maneuvered ({moved:.1f} deg)")
    pj = rig.plant_json()
    check(pj["frames_rejected"] == 0, f"no frame rejected by the plant ({pj['frames_rejected']})")
    return rig


def lockstep_sigstop(a):
    def disturb(rig):
        time.sleep(0.3)
        for p in (rig.fw, rig.plant):
            check(p.poll() is None, f"pid {p.pid} still running when frozen (mid-run)")
            p.send_signal(signal.SIGSTOP)
            time.sleep(0.4)
            p.send_signal(signal.SIGCONT)
            time.sleep(0.2)
    # 12 h (43,200 lockstep steps, ~2 s on an idle machine): both freezes land mid-run. A 3 h
    # run ended in ~0.5 s, before the second process was checked.
    lockstep_matches_sim(a, hours=12.0, name="sigstop-ls", disturb=disturb)


def last_outside(rows_t_theta, to, tol):
    last = 0.0
    for t, th in rows_t_theta:
        if abs(wrap(th - to)) > tol:
            last = t
    return last


def realtime(a, scale, name, disturb=None, hours=3.0, path_tol_deg=0.5):
    # the faster of the paper's maneuvers (-176 -> -100 deg, wn 1e-3: within 0.1 deg in 2.5 h)
    # Control and sensor period 10 s of simulation time (as scripts/hil.sh): 180 Hz loops at
    # x1800. At 1 s (1.8 kHz) a loaded 2-core host makes the controller miss samples and go
    # SAFE now and then, which turns the test into one of the scheduler. tether-sim runs the
    # same 10 s zero-order hold (its RK4 at 10 s instead of the plant's 1 s: < 1e-6 deg here).
    # --stale-cycles 10: a SAFE entry needs 100 s of simulation time (~60-140 ms of wall time)
    # without a sample, not the default 3 cycles that a loaded 2-core host hits now and then.
    rig = Rig(a, name, lockstep=False, scale=scale, frm=-176.0, to=-100.0, wn=1e-3, hours=hours,
              period_s=10, extra_fw=["--stale-cycles", "10"])
    traj, _, sj = sim_trajectory(a, rig.frm, rig.to, rig.wn, rig.zeta, hours, rig.dir, dt=10.0)
    rig.start()
    if disturb:
        disturb(rig)
    rcs = rig.wait(hours * 3600 / scale + 15)
    print(rig.tail())
    rows = common_checks(rig, rcs)
    # the plant's clock starts before the controller's first setpoint: compare from there
    shift = lead_in(rows)
    check(shift <= 0.5 * scale, f"controller took over {shift} s of simulation time after the plant started")
    worst, n = compare(rows, traj, f"real time x{scale} vs tether-sim (delayed {shift} s)", shift)
    final = float(rows[-1]["theta_deg"])
    check(abs(wrap(final - sj["final_theta_deg"])) < 0.1,
          f"final angle {final:.3f} deg within 0.1 deg of tether-sim's {sj['final_theta_deg']:.3f}")
    t_rig = last_outside([(float(r["t_s"]) - shift, float(r["theta_deg"])) for r in rows], rig.to, 0.5)
    t_sim = last_outside(sorted(traj.items()), rig.to, 0.5)
    check(abs(t_rig - t_sim) <= 0.15 * t_sim,
          f"settled within 0.5 deg of the target after {t_rig:.0f} s (tether-sim {t_sim:.0f} s, 15% allowed)")
    with open(rig.path("controller1.json")) as f:
        safe = json.load(f).get("safe_entries", 0)
    if safe:
        # the host starved a process long enough for the controller's safety net (SAFE holds the
        # target's equilibrium resistance for some cycles): the path departs, the end must not
        path_tol_deg = max(path_tol_deg, 5.0)
    check(worst < path_tol_deg,
          f"trajectory near tether-sim's (max {worst:.3g} deg < {path_tol_deg}; SAFE entries {safe})")
    return rig, worst


def realtime_x1800(a):
    realtime(a, 1800.0, "rt1800")


def realtime_x720(a):
    realtime(a, 720.0, "rt720", hours=2.5)


def realtime_sigstop(a):
    # Each freeze starts at a simulation time of the plant (wait_plant polls its CSV), not after
    # a fixed wall sleep: on a loaded host the processes start and run late, and a freeze timed
    # from the test's start landed anywhere in the maneuver (so the path and settle checks
    # depended on the host's load). The times are the old sleeps' at x1800 on an idle host:
    # the controller at 1.5 s (2700 s), the plant 1.3 s later (5040 s).
    def disturb(rig):
        if wait_plant(rig, lambda row: float(row["t_s"]) >= 2700.0 and row["ctl_mode"] == "maneuver",
                      "the plant at 2700 s with the controller in maneuver") is None:
            return
        check(rig.fw.poll() is None and rig.plant.poll() is None, "both running when frozen")
        rig.fw.send_signal(signal.SIGSTOP)
        time.sleep(0.3)  # the disturbance itself: 540 s of simulation time at x1800
        rig.fw.send_signal(signal.SIGCONT)
        if wait_plant(rig, lambda row: float(row["t_s"]) >= 5040.0, "the plant at 5040 s") is None:
            return
        rig.plant.send_signal(signal.SIGSTOP)
        time.sleep(0.3)
        rig.plant.send_signal(signal.SIGCONT)
    # a 0.3 s freeze at x1800 is 540 s (54 periods) of held setpoint: the path departs from
    # tether-sim's for a while; the end result must not
    rig, worst = realtime(a, 1800.0, "rt-sigstop", disturb, hours=4.0, path_tol_deg=5.0)
    pj = rig.plant_json()
    check(pj["samples_skipped"] > 0, f"the frozen plant skipped publications ({pj['samples_skipped']})")


def last_plant_row(rig):
    """The plant CSV's newest complete row (the plant flushes it as it runs), or None."""
    try:
        with open(rig.path("plant.csv"), "rb") as f:
            f.seek(0, os.SEEK_END)
            f.seek(max(0, f.tell() - 4096))
            tail = f.read().decode(errors="replace")
            f.seek(0)
            header = f.readline().decode(errors="replace").strip().split(",")
    except OSError:
        return None
    lines = tail.split("\n")[:-1]  # the text after the last newline is a partial row
    if not lines or len(header) < 2:
        return None
    row = lines[-1].split(",")
    return dict(zip(header, row)) if len(row) == len(header) and row[0] != header[0] else None


def wait_plant(rig, ready, what, deadline_s=60.0):
    """Waits (polling the plant CSV) until ready(row) holds for its newest row: the plant's
    simulation time, not the wall time since the start (a loaded host starts processes late)."""
    end = time.monotonic() + deadline_s
    row = None
    while time.monotonic() < end:
        row = last_plant_row(rig)
        if row is not None and ready(row):
            return row
        if rig.plant.poll() is not None or rig.fw.poll() is not None:
            break
        time.sleep(0.01)
    check(False, f"{what} within {deadline_s} s of wall time (newest plant row: "
                 f"{None if row is None else {k: row.get(k) for k in ('t_s', 'ctl_mode')}})")
    return None


def target_change(a):
    rig = Rig(a, "target", lockstep=False, scale=1800.0, frm=-176.0, to=-100.0, wn=1e-3, hours=6.0)
    rig.start()
    # mid-maneuver: 3600 s of simulation time with the controller maneuvering
    if wait_plant(rig, lambda row: float(row["t_s"]) >= 3600.0 and row["ctl_mode"] == "maneuver",
                  "the plant at 3600 s with the controller in maneuver") is None:
        rig.kill()
        return
    r = subprocess.run([a.cmd, "--bus", rig.bus, "target", "-120"], capture_output=True, text=True,
                       timeout=20)
    print(f"  tether-cmd target -120: exit {r.returncode}: {r.stdout.strip()} {r.stderr.strip()}")
    check(r.returncode == 0, "tether-cmd target accepted")
    rcs = rig.wait(30)
    print(rig.tail())
    rows = common_checks(rig, rcs)
    final = float(rows[-1]["theta_deg"])
    check(abs(wrap(final + 120.0)) < 0.2, f"the tether settled at the new target -120 deg ({final:.3f})")
    pj = rig.plant_json()
    check(pj["target_deg"] is not None and abs(pj["target_deg"] + 120.0) < 1e-3,
          f"the controller reports the new target ({pj['target_deg']})")
    t_change = [float(r["t_s"]) for r in rows if r["ctl_target_deg"] not in ("nan", "")
                and abs(float(r["ctl_target_deg"]) + 120.0) < 1e-3]
    check(bool(t_change) and 1800.0 < t_change[0] < 4 * 3600.0,
          f"target changed mid-maneuver (t = {t_change[0] if t_change else None} s)")


def clean_shutdown(a):
    rig = Rig(a, "shutdown", lockstep=False, scale=200.0, hours=10.0)
    rig.start()
    time.sleep(2.5)
    rig.fw.send_signal(signal.SIGTERM)
    rig.plant.send_signal(signal.SIGTERM)
    rcs = rig.wait(10)
    print(rig.tail())
    check(rcs["plant"] == 0, f"tether-plant exits 0 on SIGTERM ({rcs['plant']})")
    check(rcs["fw"] == 0, f"tether-fw exits 0 on SIGTERM ({rcs['fw']})")
    with open(rig.path("plant.csv")) as f:
        text = f.read()
    lines = text.splitlines()
    ncol = len(lines[0].split(","))
    check(text.endswith("\n") and all(len(l.split(",")) == ncol for l in lines),
          f"plant CSV complete: {len(lines) - 1} rows, every one with {ncol} fields")
    check(len(lines) - 1 >= 300, "plant CSV holds the run (>= 300 rows at x200 over 2.5 s)")
    pj = rig.plant_json()
    check(pj["stop_reason"] == "SIGTERM", f"plant summary says SIGTERM ({pj['stop_reason']})")
    check(abs(pj["sim_time_s"] - float(lines[-1].split(",")[0])) < 1.01,
          "plant summary time matches the last CSV row")
    with open(rig.path("plant.out")) as f:
        check("tether-plant: summary:" in f.read(), "plant printed its summary line")
    check(os.path.exists(rig.path("controller1.json")), "controller wrote its JSON summary")
    with open(rig.path("bus.log")) as f:
        log = f.read().splitlines()
    check(len(log) > 1000 and all(l.startswith("(") and "#" in l for l in log),
          f"bus log complete candump lines ({len(log)})")


def controller_restart(a):
    # Long enough (43200 one-second steps) that the kill 0.6 s of wall time after the start
    # lands mid-run even on an idle machine stepping 20k+ steps/s.
    hours = 12.0
    rig = Rig(a, "restart", lockstep=True, hours=hours)
    traj, res_sim, _ = sim_trajectory(a, rig.frm, rig.to, rig.wn, rig.zeta, hours, rig.dir)
    rig.start()
    time.sleep(0.6)
    rig.fw.kill()  # SIGKILL: no chance to clean up
    rig.fw.wait()
    time.sleep(0.6)
    rig.start_fw()
    rcs = rig.wait(60)
    print(rig.tail())
    rows = common_checks(rig, rcs)
    shift = lead_in(rows)
    res = [float(r["res_applied_ohm"]) for r in rows]
    jumps = [abs(res[i + 1] - res[i]) for i in range(shift + 1, len(res) - 1)]
    sim_jumps = [abs(res_sim[t + 1] - res_sim[t]) for t in sorted(res_sim)[:-1] if t + 1 in res_sim]
    check(max(res) <= 1.2 * max(res_sim.values()) + 1.0,
          f"no wild setpoint: max Res_u {max(res):.1f} vs tether-sim {max(res_sim.values()):.1f} Ohm")
    check(max(jumps) <= 5.0 * max(sim_jumps) + 1.0,
          f"no jump in the resistance: largest step {max(jumps):.2f} Ohm vs tether-sim {max(sim_jumps):.2f}")
    worst, _ = compare(rows, traj, "after a controller restart vs tether-sim", shift)
    check(worst < 0.05, f"trajectory continues as tether-sim's (max {worst:.3g} deg)")
    c1, c2 = load_csv(rig.path("controller1.csv")), load_csv(rig.path("controller2.csv"))
    c1 = [r for r in c1 if r.get("sample") not in (None, "") and None not in r.values()]
    last1 = int(c1[-1]["sample"]) if c1 else -1  # SIGKILL may cut the last line
    first2 = int(c2[0]["sample"]) if c2 else -1
    total = int(round(hours * 3600.0))
    check(0 < last1 < 0.9 * total and first2 >= last1,
          f"killed mid-maneuver (first controller's last sample {last1}), the new one joined at "
          f"sample {first2}")


def vcan_lockstep(a):
    rig = Rig(a, "vcan", lockstep=True, hours=200 / 3600.0)
    traj, _, _ = sim_trajectory(a, rig.frm, rig.to, rig.wn, rig.zeta, 200 / 3600.0, rig.dir)
    rig.start()
    rcs = rig.wait(120)
    print(rig.tail())
    rows = common_checks(rig, rcs)
    shift = lead_in(rows)
    worst, n = compare(rows, traj, f"vcan0 lockstep vs tether-sim (delayed {shift} steps)", shift)
    check(n >= 199 - shift, f"every step compared ({n})")
    check(worst < 1e-3, f"vcan0 lockstep equals tether-sim within 1e-3 deg (max {worst:.3g})")
    pj = rig.plant_json()
    check(pj["bus"] == "vcan0", f"ran on vcan0 ({pj['bus']})")


def law_switch_lockstep(a):
    """The operator picks the law per maneuver over the bus (OperatorLaw 0x202, tether-cmd law):
    a law change alone is refused during a maneuver (counted), with a new target it is applied,
    and the status frame's law bit reports it (tether-cmd confirms from it)."""
    # 12 h = 43,200 lockstep steps (a few seconds of wall time): the commands below take well
    # under one second, the minimum-time maneuver to -20 deg about an hour of simulation time.
    rig = Rig(a, "law", lockstep=True, hours=12.0)
    rig.start()
    time.sleep(0.2)

    def cmd(*args, timeout_s="2"):
        r = subprocess.run([a.cmd, "--bus", rig.bus, "--timeout-s", timeout_s, *args], capture_output=True,
                           text=True, timeout=20)
        print(f"  tether-cmd {' '.join(args)}: exit {r.returncode}: {r.stdout.strip()} {r.stderr.strip()}")
        return r

    before = {}
    for _ in range(20):  # past BOOT (a law request there would be taken for the next maneuver)
        r = cmd("status", "--json")
        before = json.loads(r.stdout) if r.returncode == 0 else {}
        if before.get("mode") == "maneuver":
            break
        time.sleep(0.05)
    check(before.get("law") == "eq13" and before.get("mode") == "maneuver",
          f"the status shows the maneuver on eq13 ({before.get('mode')}, {before.get('law')})")
    check(before.get("estimator_state") in ("off", "estimating"),
          f"the status carries the estimate frame (estimator_state {before.get('estimator_state')})")
    r = cmd("law", "mintime", timeout_s="0.4")
    check(r.returncode == 1 and "refused during a maneuver" in r.stderr,
          "a law change alone during the maneuver is refused (exit 1, says why)")
    r = cmd("law", "mintime", "--target", "-20")
    check(r.returncode == 0 and "law=mintime" in r.stdout and "target_deg=-20.0000" in r.stdout,
          "law and new target together are confirmed by the status frame's law bit")
    r = cmd("status", "--json")
    after = json.loads(r.stdout) if r.returncode == 0 else {}
    check(after.get("law") == "mintime", f"the status frame's law bit now says mintime ({after.get('law')})")
    rcs = rig.wait(60)
    print(rig.tail())
    common_checks(rig, rcs)
    rows = load_csv(rig.path("controller1.csv"))
    laws = [r["law"] for r in rows]
    switch = laws.index("mintime") if "mintime" in laws else -1
    check(switch > 0 and all(l == "eq13" for l in laws[:switch]) and all(l == "mintime" for l in laws[switch:]),
          f"the controller's CSV switches from eq13 to mintime once (at row {switch})")
    with open(rig.path("controller1.json")) as f:
        cj = json.load(f)
    check(cj.get("law") == "mintime" and cj.get("law_requests_refused") == 1,
          f"the controller's summary: law {cj.get('law')}, {cj.get('law_requests_refused')} law request refused")
    final = float(rows[-1]["theta_deg"])
    check(abs(wrap(final + 20.0)) < 0.1, f"the minimum-time law took the tether to the new target -20 deg ({final:.3f})")


SCENARIOS = {
    "lockstep_matches_sim": lambda a: lockstep_matches_sim(a),
    "lockstep_sigstop": lockstep_sigstop,
    "realtime_x1800": realtime_x1800,
    "realtime_x720": realtime_x720,
    "realtime_sigstop": realtime_sigstop,
    "target_change": target_change,
    "clean_shutdown": clean_shutdown,
    "controller_restart": controller_restart,
    "vcan_lockstep": vcan_lockstep,
    "law_switch_lockstep": law_switch_lockstep,
}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scenario", choices=sorted(SCENARIOS))
    ap.add_argument("--plant", required=True)
    ap.add_argument("--fw", required=True)
    ap.add_argument("--cmd", required=True)
    ap.add_argument("--sim", required=True)
    ap.add_argument("--bus", choices=["unix", "vcan"], default="unix")
    a = ap.parse_args()
    for b in (a.plant, a.fw, a.cmd, a.sim):
        if not os.access(b, os.X_OK):
            print(f"FAIL: {b} is not an executable (build it first)")
            return 1
    print(f"scenario {a.scenario} on the {a.bus} bus", flush=True)
    t0 = time.monotonic()
    terminate_on_sigterm()
    try:
        SCENARIOS[a.scenario](a)
    finally:
        for rig in RIGS:
            rig.procs.close(timeout_s=3)
    print(f"{a.scenario}: {'PASS' if not FAILS else 'FAIL'} in {time.monotonic() - t0:.1f} s wall")
    return 0 if not FAILS else 1


if __name__ == "__main__":
    sys.exit(main())
