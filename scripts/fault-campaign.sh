#!/usr/bin/env bash
# Fault campaign: runs every fault against the real rig (tether-plant + tether-fw, joined by
# tether-gw: controller on unix:ctl, plant on unix:plant) and prints one table row per scenario:
#   fault, detected, detection latency (cycles, sim s), mode entered, max and final angle error,
#   recovered, telemetry rows lost.
#   scripts/fault-campaign.sh [--mode lockstep|realtime|both] [--json] [--only a,b,...] [--quick]
#                             [--out DIR] [--vcan]
#   --mode      lockstep (deterministic), realtime (time scale x1800), both (default)
#   --json      one JSON object per scenario (fault, detected, latency_cycles, recovered,
#               final_error_deg, rows_lost, ...) instead of the table
#   --quick     a small subset with a shorter run (the ctest test)
#   --vcan      also run the vcan-only scenarios (ip link down/up, cangw bit flips) inside
#               scripts/vcan-vm.sh (or natively where vcan0 exists)
#   --junit F   also write JUnit XML to F (one test case per scenario; scripts/test.sh counts it)
# Exit status: 0 when every scenario meets its expectation, 1 otherwise, 2 on bad arguments.
# The maneuver is the paper's Fig. 6 (-82.82 -> -14.08 deg, zeta 1, wn 1.7e-4) at 10 s control
# steps; faults start at t = 10000 s and are cleared at 13000 s (see docs/faults.md).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
source "$ROOT/scripts/lib/fault-common.sh"
trap - EXIT INT TERM
args=("$@")
if [[ " ${args[*]} " == *" --vcan-inner "* ]]; then :; fi
command -v python3 >/dev/null || fault_die "python3 is required" 1
export FAULT_ROOT
for b in tether-gw tether-canutil tether-fault tether-plant tether-fw; do
  p=$(fault_bin "$b") || exit 1
  export "BIN_${b//-/_}=$p"
done
exec python3 - "${args[@]}" <<'PY'
import csv, json, math, os, re, shutil, signal, subprocess, sys, time

ROOT = os.environ["FAULT_ROOT"]
BIN = {k[4:].replace("_", "-"): v for k, v in os.environ.items() if k.startswith("BIN_tether")}
SCRIPTS = os.path.join(ROOT, "scripts")

def die(msg, code=2):
    print(f"fault-campaign: {msg}", file=sys.stderr)
    sys.exit(code)

argv = sys.argv[1:]
opt = {"mode": "both", "json": False, "only": None, "quick": False, "out": None, "vcan": False, "junit": None}
i = 0
while i < len(argv):
    a = argv[i]
    if a == "--mode" and i + 1 < len(argv):
        opt["mode"] = argv[i + 1]; i += 2
    elif a == "--json":
        opt["json"] = True; i += 1
    elif a == "--quick":
        opt["quick"] = True; i += 1
    elif a == "--vcan":
        opt["vcan"] = True; i += 1
    elif a == "--only" and i + 1 < len(argv):
        opt["only"] = argv[i + 1].split(","); i += 2
    elif a == "--out" and i + 1 < len(argv):
        opt["out"] = argv[i + 1]; i += 2
    elif a == "--junit" and i + 1 < len(argv):
        opt["junit"] = argv[i + 1]; i += 2
    elif a in ("-h", "--help"):
        with open(os.path.join(SCRIPTS, "fault-campaign.sh")) as f:
            for line in f.readlines()[1:16]:
                print(line[2:].rstrip())
        sys.exit(0)
    else:
        die(f"unknown or incomplete argument '{a}' (see --help)")
if opt["mode"] not in ("lockstep", "realtime", "both", "vcan"):
    die("--mode must be lockstep, realtime or both")

PERIOD = 10.0
DURATION = 80000.0
T_INJ, T_CLR = 10000.0, 13000.0
TARGET, FROM, WN, ZETA = -14.08, -82.82, 1.7e-4, 1.0
SCALE = 1800.0
STALL_S = 3.0
TOL_DEG = 0.1           # recovered: back in MANEUVER and within this of the fault-free run
SETS = ["--set", f"controller.period_s={PERIOD}", "--set", f"sensor.period_s={PERIOD}",
        "--set", f"plant.step_s={PERIOD}"]
OUT = opt["out"] or os.path.join(ROOT, "build-faults" if os.path.isdir(os.path.join(ROOT, "build-faults")) else "build",
                                 "fault-campaign")

def tf(*a):
    out = subprocess.run([BIN["tether-fault"], "--print", *a], check=True, capture_output=True, text=True).stdout
    return out.split()

def at(t, *fault):   # scheduled FaultInject frames (primer + command) towards the plant
    return [f"{t:g} ab {fr}" for fr in tf(*fault)]

def sensor(kind, *val):
    return {"at": at(T_INJ, kind, *val) + at(T_CLR, kind, "--clear")}

# expect: "detect" (must be detected and recover), "undetectable" (documented: must recover,
# detection not required), "stall" (lockstep only: time stands still, must not crash).
SC = []
def sc(name, modes, expect="detect", **kw):
    SC.append(dict(name=name, modes=modes, expect=expect, **kw))

LS, RT, BOTH = ("lockstep",), ("realtime",), ("lockstep", "realtime")
sc("baseline", BOTH, expect="none")
# sensor faults (FaultInject through the gateway at T_INJ, cleared at T_CLR: deterministic)
sc("sensor-stuck", BOTH, **sensor("stuck", "--value-deg", "-60"))
sc("sensor-hold", BOTH, **sensor("hold"))
sc("sensor-bias-10deg", BOTH, **sensor("bias", "--value-deg", "10"))
sc("sensor-bias-2deg", LS, expect="undetectable", **sensor("bias", "--value-deg", "2"))
sc("sensor-bias-0.01deg", LS, expect="undetectable", **sensor("bias", "--value-deg", "0.01"))
sc("sensor-noise-0.01rad", LS, expect="undetectable", **sensor("noise", "--value", "0.01"))
sc("sensor-noise-0.2rad", BOTH, **sensor("noise", "--value", "0.2"))
sc("sensor-nan", BOTH, **sensor("nan"))
sc("sensor-range", BOTH, **sensor("range", "--value", "10"))
sc("sensor-dropout", BOTH, **sensor("dropout"))
sc("actuator-stuck-150ohm", BOTH, **{"at": at(T_INJ, "res-stuck", "--value", "150") + at(T_CLR, "res-stuck", "--clear")})
sc("actuator-open", BOTH, **{"at": at(T_INJ, "res-open") + at(T_CLR, "res-open", "--clear")})
# bus faults through the gateway
sc("drop-sensor-50pct", LS, rules=[f"drop id=0x110 p=0.5 n=20 from_s={T_INJ:g}"])
sc("drop-sensor-30pct", RT, rules=[f"drop id=0x110 p=0.3 from_s={T_INJ:g} to_s={T_CLR:g}"])
sc("drop-setpoint", BOTH, rules=[f"drop id=0x100 from_s={T_INJ:g} to_s={T_CLR:g}"])
sc("delay-sensor-20ms", BOTH, expect="undetectable", rules=[f"delay id=0x110/0x7FC ms=20 jitter_ms=5 from_s={T_INJ:g} to_s={T_INJ + 600:g}"])
sc("dup-sensor", BOTH, rules=[f"dup id=0x110 n=5 from_s={T_INJ:g}"])
sc("reorder-sensor", BOTH, expect="undetectable", rules=[f"reorder id=0x110 n=5 from_s={T_INJ:g}"])
sc("flip-sensor", BOTH, rules=[f"flip id=0x110 bits=1 n=5 from_s={T_INJ:g}"])
sc("flip-setpoint", BOTH, rules=[f"flip id=0x100 bits=1 n=5 from_s={T_INJ:g}"], detector="plant")
sc("spoof-counter", BOTH, action=("spoof", ["--id", "110", "--counter-delta", "8", "--count", "3"]))
sc("spoof-data-id", BOTH, action=("spoof", ["--id", "110", "--counter-delta", "1", "--data-id", "E111", "--count", "3"]))
sc("replay-old-sensor", BOTH, action=("replay", []))
sc("flood-id0", BOTH, action=("flood", ["--duration-s", "2"]))
sc("partition-5s", BOTH, action=("partition", ["--duration-s", "5"]))
sc("busdown-2s", BOTH, action=("busdown", ["--duration-s", "2"]))
sc("freeze-plant-5s", BOTH, action=("freeze", "plant", ["--duration-s", "5"]))
sc("freeze-fw-5s", BOTH, action=("freeze", "fw", ["--duration-s", "5"]))
sc("restart-plant", RT, action=("kill", "plant", ["--duration-s", "1"]))
sc("restart-fw", BOTH, action=("kill", "fw", ["--duration-s", "1"]), detector="restart")

# Real time runs take DURATION / SCALE = 44 s of wall time each: the faults whose behaviour
# depends on wall-clock timing run there, the rest only in lockstep.
RT_SET = {"baseline", "drop-sensor-30pct", "delay-sensor-20ms", "sensor-dropout", "partition-5s",
          "freeze-plant-5s", "restart-fw", "flood-id0"}
for s_ in SC:
    s_["modes"] = tuple(m for m in s_["modes"] if m != "realtime" or s_["name"] in RT_SET)
VC = ("vcan",)
sc("vcan-baseline", VC, expect="none")
sc("vcan-busdown-5s", VC, action=("busdown", ["--duration-s", "5"]))
sc("vcan-cangw-flip", VC, action=("cangw", ["--duration-s", "3"]))
QUICK = ["baseline", "sensor-stuck", "flip-sensor"]
if opt["quick"]:
    opt["mode"] = "lockstep"
    SC = [s for s in SC if s["name"] in QUICK]
if opt["only"]:
    unknown = set(opt["only"]) - {s["name"] for s in SC}
    if unknown:
        die(f"unknown scenario(s): {', '.join(sorted(unknown))}")
    SC = [s for s in SC if s["name"] in opt["only"] or s["name"] == "baseline"]

def gw_stats(sock):
    r = subprocess.run([BIN["tether-gw"], "ctl", sock, "stats"], capture_output=True, text=True)
    d = {}
    for tok in r.stdout.split()[1:]:
        k, _, v = tok.partition("=")
        d[k] = v
    return d

def wait_sim(sock, t, deadline):
    while time.monotonic() < deadline:
        s = gw_stats(sock)
        if s and float(s.get("sim_t", "-1")) >= t:
            return float(s["sim_t"])
        time.sleep(0.005)
    return None

def read_csv(path):
    if not os.path.exists(path):
        return []
    with open(path) as f:
        # a process killed mid-write leaves a truncated last line: keep complete rows only
        return [r for r in csv.DictReader(f) if None not in r.values() and None not in r]

def run(s, mode):
    ctl_bus, plant_bus = ("vcan0", "vcan1") if mode == "vcan" else ("unix:ctl", "unix:plant")
    d = os.path.join(OUT, mode, s["name"])
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(d)
    env = dict(os.environ, TETHER_BUS_DIR=os.path.join(d, "bus"), TETHER_BIN_DIR=os.path.dirname(os.path.dirname(os.path.dirname(BIN["tether-gw"]))))
    timing = ["--lockstep"] if mode in ("lockstep", "vcan") else ["--time-scale", f"{SCALE:g}"]
    # the control socket lives in /tmp: AF_UNIX sockets cannot be bound on the VM's 9p mounts
    sock = f"/tmp/fault-campaign-{os.getpid()}-{mode}-{s['name']}.sock"
    logs = []
    def start(name, cmd):
        f = open(os.path.join(d, name + ".log"), "w")
        logs.append(f)
        p = subprocess.Popen(cmd, stdout=f, stderr=subprocess.STDOUT, env=env, start_new_session=True)
        LIVE.add(p.pid)
        with open(os.path.join(d, name + ".pid"), "w") as pf:
            pf.write(str(p.pid))
        return p
    gw_cmd = [BIN["tether-gw"], "--a", ctl_bus, "--b", plant_bus, "--control", sock, "--json-summary", os.path.join(d, "gw.json")]
    for r in s.get("rules", []):
        gw_cmd += ["--rule", r]
    for a in s.get("at", []):
        gw_cmd += ["--at", a]
    procs = {}
    procs["gw"] = start("gw", gw_cmd)
    time.sleep(0.15)
    plant_cmd = [BIN["tether-plant"], "--bus", plant_bus, *timing, "--from", str(FROM), "--duration-s", f"{DURATION:g}", *SETS]
    procs["plant"] = start("plant", plant_cmd + ["--csv", os.path.join(d, "plant.csv"), "--json-summary", os.path.join(d, "plant.json")])
    time.sleep(0.15)
    fw_cmd = [BIN["tether-fw"], "--bus", ctl_bus, *timing, "--target", str(TARGET), "--wn", str(WN), "--zeta", str(ZETA),
              "--mode", "maneuver", "--duration-s", f"{DURATION:g}", *SETS]
    procs["fw"] = start("fw", fw_cmd + ["--csv", os.path.join(d, "fw.csv"), "--json-summary", os.path.join(d, "fw.json")])
    wall0 = time.monotonic()
    limit = wall0 + (120 if mode == "lockstep" else 400 if mode == "vcan" else DURATION / SCALE + 60)
    t_inj = T_INJ
    notes = []
    notes_info = []
    act = s.get("action")
    restarted = {}
    if act:
        got = wait_sim(sock, T_INJ, limit)
        if got is None:
            notes.append("never reached the injection time")
        else:
            t_inj = got
            kind = act[0]
            if kind in ("spoof", "replay", "flood"):
                cmd = [os.path.join(SCRIPTS, f"fault-{kind}.sh"), "--bus", ctl_bus, *act[1]]
                if kind == "replay":
                    cmd += ["--record-s", "0.3", "--wait-s", "0.2", "--id", "110"]
            elif kind == "partition":
                cmd = [os.path.join(SCRIPTS, "fault-partition.sh"), "--gw", sock, *act[1]]
            elif kind == "busdown":
                cmd = [os.path.join(SCRIPTS, "fault-busdown.sh"), "--bus", ctl_bus, "--gw", sock, *act[1]]
            elif kind == "cangw":   # kernel gateway: a second, bit-flipping route of 0x110 to the controller
                cmd = [os.path.join(SCRIPTS, "fault-flip.sh"), "--cangw", plant_bus, ctl_bus, "--id", "110",
                       "--byte", "3", "--mask", "01", *act[1]]
            elif kind == "freeze":
                cmd = [os.path.join(SCRIPTS, "fault-node.sh"), "freeze", "--pid-file", os.path.join(d, act[1] + ".pid"), *act[2]]
            elif kind == "kill":
                who = act[1]
                base = plant_cmd if who == "plant" else fw_cmd
                extra = ["--csv", os.path.join(d, who + "2.csv"), "--json-summary", os.path.join(d, who + "2.json")]
                rc = " ".join(base + extra) + f" >{os.path.join(d, who + '2.log')} 2>&1"
                cmd = [os.path.join(SCRIPTS, "fault-node.sh"), "kill", "--pid-file", os.path.join(d, who + ".pid"),
                       "--restart-cmd", "exec " + rc, *act[2]]
                restarted[who] = True
            # The fault takes effect when the script says so; the simulation time read from the
            # gateway right then is the injection time (exact while a partition or a freeze
            # holds lockstep time still; a few cycles late for one-shot frame faults).
            flog = open(os.path.join(d, "fault.log"), "w")
            flog.write(" ".join(cmd) + "\n"); flog.flush()
            fp = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
            marked = False
            for line in fp.stdout:
                flog.write(line); flog.flush()
                # spoof/replay/flood (tether-canutil) say at which simulation time their first
                # frame went out: that is the injection time (the gateway's clock, read after
                # the script's message, can be hundreds of lockstep cycles later)
                m = re.search(r"first frame sent at sim_t=([0-9.]+) s", line)
                if m and not marked:
                    t_inj = float(m.group(1))
                    marked = True
                    continue
                if not marked and ("holding the fault" in line or "is down" in line or "cangw routes" in line or "forged frame" in line or "replayed" in line
                                   or "killed" in line):
                    st = gw_stats(sock)
                    if st:
                        t_inj = float(st.get("sim_t", t_inj))
                    marked = True
            fp.wait(timeout=60)
            flog.close()
            if fp.returncode != 0:
                notes.append(f"fault script exit {fp.returncode}")
    # wait for the controller (the original one or, after a kill, the restarted one)
    def fw_alive():
        if "fw" in restarted:
            try:
                pid = int(open(os.path.join(d, "fw.pid")).read())
                os.kill(pid, 0)
                return pid
            except (OSError, ValueError):
                return None
        return procs["fw"].pid if procs["fw"].poll() is None else None
    stalled = False
    # Lockstep stall guard: while the sensor is invalid the controller does not step the plant,
    # so simulation time never reaches T_CLR and the scheduled clear never fires. If time
    # stands still inside the fault window for STALL_S wall seconds, the campaign sends the
    # clearing frames itself (straight onto the plant's bus) and says so.
    clear_frames = [a.split()[2] for a in s.get("at", []) if float(a.split()[0]) >= T_CLR]
    last_t, since, cleared_at = None, time.monotonic(), None
    while fw_alive() and time.monotonic() < limit:
        time.sleep(0.05)
        if not clear_frames and not cleared_at:
            continue
        st = gw_stats(sock)
        t = float(st.get("sim_t", "-1")) if st else -1
        if t != last_t:
            last_t, since = t, time.monotonic()
        elif clear_frames and T_INJ <= t < T_CLR and time.monotonic() - since > STALL_S:
            subprocess.run([BIN["tether-canutil"], "send", plant_bus, *clear_frames], env=env,
                           capture_output=True, timeout=10)
            notes_info.append(f"lockstep stalled at t={t:g} s (no valid sample): fault cleared after {STALL_S:g} s wall")
            clear_frames = []
            cleared_at = time.monotonic()
        if (not clear_frames and cleared_at and time.monotonic() - since > 2 * STALL_S
                and time.monotonic() - cleared_at > 2 * STALL_S):
            notes.append(f"lockstep deadlock at t={t:g} s: still no valid sample {2 * STALL_S:g} s after the fault was cleared")
            break
    if fw_alive():
        stalled = True
        if not any("deadlock" in n for n in notes):
            notes.append("run did not finish in time (stopped)")
    fw_rc = procs["fw"].poll() if "fw" not in restarted else 0
    # stop everyone else (SIGINT: clean stop, files flushed)
    pids = []
    for who in ("fw", "plant", "gw"):
        try:
            pids.append(int(open(os.path.join(d, who + ".pid")).read()))
        except (OSError, ValueError):
            pass
    for p in pids:
        try:
            os.kill(p, signal.SIGCONT); os.kill(p, signal.SIGINT)
        except OSError:
            pass
    end = time.monotonic() + 10
    for name, p in procs.items():
        try:
            p.wait(timeout=max(0.1, end - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill(); notes.append(f"{name} needed SIGKILL")
    for p in pids:   # restarted processes are not our children
        for _ in range(100):
            try:
                os.kill(p, 0); time.sleep(0.05)
            except OSError:
                break
    if "fw" not in restarted and fw_rc not in (0, None):
        notes.append(f"tether-fw exit {fw_rc}")
    if "plant" not in restarted and procs["plant"].returncode not in (0, -2, 130):
        notes.append(f"tether-plant exit {procs['plant'].returncode}")
    for f in logs:
        f.close()
    wall = time.monotonic() - wall0
    r = analyse(s, mode, d, t_inj, stalled, notes, wall)
    r["notes"] = notes_info
    return r

BASE = {}
LIVE = set()   # process-group leaders started by run() (stopped on errors and Ctrl-C)

def analyse(s, mode, d, t_inj, stalled, notes, wall):
    fw = read_csv(os.path.join(d, "fw.csv")) + read_csv(os.path.join(d, "fw2.csv"))
    plant = read_csv(os.path.join(d, "plant.csv"))
    plant2 = read_csv(os.path.join(d, "plant2.csv"))
    res = {"fault": s["name"], "mode": mode, "expect": s["expect"], "t_inject_s": round(t_inj, 3)}
    # invalid setpoints: every command the controller logged must be finite and in range
    bad_cmd = 0
    for r in fw:
        try:
            v = float(r["res_u_cmd_ohm"])
            if not (math.isfinite(v) and 0 <= v <= 100000):
                bad_cmd += 1
        except (KeyError, ValueError):
            bad_cmd += 1
    # detection: first controller row at or after the injection with a fault flag or a mode
    # change. A row's simulation time is the controller's clock (ctrl_time_s) mapped onto the
    # plant's by the offset of the last row that used a sample before the injection: t_s is the
    # time of the last sample received, and stands still while no sample arrives (a partition),
    # which would otherwise put the detection at the end of the fault.
    offset = None
    for r in fw:
        if float(r["t_s"]) + 1e-6 >= t_inj:
            break
        if r.get("sample_used") == "1":
            offset = float(r["t_s"]) - float(r["ctrl_time_s"])
    def row_time(r):
        return float(r["ctrl_time_s"]) + offset if offset is not None else float(r["t_s"])
    det = None
    det_t = None
    for r in fw:
        t = row_time(r)
        if t + 1e-6 < t_inj:
            continue
        if int(r["fault_flags"]) != 0 or r["mode"] not in ("maneuver",):
            det, det_t = r, t
            break
    detector = s.get("detector", "controller")
    if detector == "plant":   # a corrupted setpoint is the plant's to reject
        pj = load_json(os.path.join(d, "plant.json"))
        rej = pj.get("rejected", {}) if pj else {}
        n = sum(int(v) for v in rej.values()) if isinstance(rej, dict) else 0
        res["detected"] = n > 0
        res["detector"] = f"plant rejected {n} frames"
        res["latency_cycles"] = 0 if n > 0 else None
        res["latency_s"] = 0.0 if n > 0 else None
        res["mode_entered"] = "maneuver"
    elif detector == "restart":
        pj = load_json(os.path.join(d, "plant.json"))
        seen = pj.get("controller_restarts_seen", 0) if pj else 0
        res["detected"] = seen > 0
        res["detector"] = f"plant saw {seen} controller restart(s)"
        res["latency_cycles"] = None
        res["latency_s"] = None
        res["mode_entered"] = "restart"
    else:
        res["detected"] = det is not None
        # cycles from the injection to the first flagged row (its sample time), at least 1:
        # 1 = flagged in the first control cycle that received faulty data
        res["latency_cycles"] = max(1, int(round((det_t - t_inj) / PERIOD))) if det else None
        res["latency_s"] = res["latency_cycles"] * PERIOD if det else None
        res["mode_entered"] = det["mode"] if det else "maneuver"
        res["fault_flags"] = int(det["fault_flags"]) if det else 0
    # angle errors from the plant's truth against the fault-free run of the same mode
    truth = [(float(r["t_s"]), float(r["theta_deg"])) for r in plant + plant2]
    final = truth[-1] if truth else (0.0, float("nan"))
    res["final_t_s"] = final[0]
    res["final_error_deg"] = round(abs(final[1] - TARGET), 4)
    base = BASE.get(mode)
    if base is not None and truth:
        dev = [abs(th - base[t]) for t, th in truth if t in base and t >= t_inj - 1e-6]
        res["max_error_deg"] = round(max(dev), 4) if dev else None
        res["final_dev_deg"] = round(abs(final[1] - base[max(base)]), 4) if base else None
    else:
        res["max_error_deg"] = 0.0
        res["final_dev_deg"] = 0.0
    # telemetry rows lost: gaps in the plant's truth rows + rows the controller's CSV dropped
    lost = 0
    for rows in (plant, plant2):
        idx = [int(r["sample"]) for r in rows]
        for a, b in zip(idx, idx[1:]):
            if b > a + 1:
                lost += b - a - 1
    for name in ("fw.json", "fw2.json"):
        j = load_json(os.path.join(d, name))
        if j:
            lost += int(j.get("csv_rows_dropped", 0))
    for name in ("plant.json", "plant2.json"):
        j = load_json(os.path.join(d, name))
        if j:
            lost += int(j.get("csv_write_errors", 0))
    res["rows_lost"] = lost
    last = fw[-1] if fw else None
    res["final_mode"] = last["mode"] if last else "none"
    finished = final[0] >= DURATION - PERIOD - 1e-6
    res["recovered"] = bool(finished and last and last["mode"] == "maneuver" and int(last["fault_flags"]) == 0
                            and (res.get("final_dev_deg") or 0) <= TOL_DEG)
    res["bad_setpoints"] = bad_cmd
    res["wall_s"] = round(wall, 1)
    # pass / fall short
    short = list(notes)
    if not truth or not fw:
        short.append("no telemetry")
    if bad_cmd:
        short.append(f"{bad_cmd} invalid setpoints")
    if s["expect"] == "detect" and not res["detected"]:
        short.append("not detected")
    if s["expect"] != "none" and not res["recovered"]:
        short.append("not recovered")
    if s["expect"] == "none" and (res["detected"] or not res["recovered"]):
        short.append("baseline not clean")
    if lost:
        short.append(f"{lost} rows lost")
    res["ok"] = not short
    res["problems"] = short
    return res

def load_json(p):
    try:
        with open(p) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None

modes = ["lockstep", "realtime"] if opt["mode"] == "both" else [opt["mode"]]
vm_results = None
if opt["vcan"] and opt["mode"] != "vcan":
    native = subprocess.run(["ip", "link", "show", "vcan0"], capture_output=True).returncode == 0
    inner = [os.path.join(SCRIPTS, "fault-campaign.sh"), "--mode", "vcan", "--json", "--out", os.path.join(OUT, "vcan-vm")]
    cmd = inner if native else [os.path.join(SCRIPTS, "vcan-vm.sh"), "--timeout", "900", "--results", OUT, "--", *inner]
    vm_results = cmd
GLOBALS_FOR = {}   # per-mode (duration, injection, clear) overrides; none: the VM runs the full maneuver
results = []
hdr = f"{'fault':24} {'mode':8} {'det':4} {'lat_cyc':>7} {'lat_s':>7} {'mode_entered':12} {'max_err':>8} {'final_err':>9} {'rec':4} {'lost':>4}  result"
if not opt["json"]:
    dur, tin, tcl = GLOBALS_FOR.get(modes[0], (DURATION, T_INJ, T_CLR))
    print(f"fault-campaign: Fig. 6 maneuver, {PERIOD:g} s steps, {dur:g} s, faults at {tin:g} s cleared at {tcl:g} s; output in {OUT}")
    print(hdr)
def stop_everything(scenario_dir=None):
    """Stops every rig process the campaign started (and those restarted from pid files)."""
    pids = set(LIVE)
    if scenario_dir:
        for name in ("fw", "plant", "gw"):
            try:
                pids.add(int(open(os.path.join(scenario_dir, name + ".pid")).read()))
            except (OSError, ValueError):
                pass
    for sig in (signal.SIGCONT, signal.SIGINT):
        for pid in pids:
            for kill in (os.killpg, os.kill):
                try:
                    kill(pid, sig)
                except OSError:
                    pass
    deadline = time.monotonic() + 5
    for pid in pids:
        while time.monotonic() < deadline:
            try:
                os.kill(pid, 0)
            except OSError:
                break
            try:
                os.waitpid(pid, os.WNOHANG)
            except OSError:
                pass
            time.sleep(0.05)
        else:
            try:
                os.killpg(pid, signal.SIGKILL)
            except OSError:
                pass
    LIVE.clear()

def on_term(signum, frame):
    raise KeyboardInterrupt
signal.signal(signal.SIGTERM, on_term)

for mode in modes:
    if mode in GLOBALS_FOR:
        DURATION, T_INJ, T_CLR = GLOBALS_FOR[mode]
    for s in SC:
        if mode not in s["modes"]:
            continue
        sdir = os.path.join(OUT, mode, s["name"])
        try:
            r = run(s, mode)
        except KeyboardInterrupt:
            stop_everything(sdir)
            print("fault-campaign: interrupted; every rig process stopped", file=sys.stderr)
            sys.exit(130)
        except Exception as e:   # a campaign bug or a missing binary: the scenario fails, the rest runs
            stop_everything(sdir)
            r = {"fault": s["name"], "mode": mode, "ok": False, "detected": False, "latency_cycles": None,
                 "latency_s": None, "mode_entered": "-", "max_error_deg": None, "final_error_deg": float("nan"),
                 "recovered": False, "rows_lost": 0, "problems": [f"campaign error: {type(e).__name__}: {e}"]}
        LIVE.clear()
        if s["name"] in ("baseline", "vcan-baseline"):
            d = os.path.join(OUT, mode, s["name"])
            BASE[mode] = {float(x["t_s"]): float(x["theta_deg"]) for x in read_csv(os.path.join(d, "plant.csv"))}
        results.append(r)
        if opt["json"]:
            print(json.dumps(r), flush=True)
        else:
            f = lambda v, fmt: format("-", ">" + fmt.rstrip("dfe").split(".")[0]) if v is None else format(v, fmt)
            print(f"{r['fault']:24} {mode:8} {'yes' if r['detected'] else 'no':4} {f(r['latency_cycles'], '7d')} "
                  f"{f(r['latency_s'], '7.0f')} {r['mode_entered']:12} {f(r['max_error_deg'], '8.3f')} "
                  f"{f(r['final_error_deg'], '9.3f')} {'yes' if r['recovered'] else 'no':4} {r['rows_lost']:4d}  "
                  f"{'ok' if r['ok'] else 'SHORT: ' + '; '.join(r['problems'])}", flush=True)
if vm_results:
    os.makedirs(OUT, exist_ok=True)
    vm = subprocess.run(vm_results, capture_output=True, text=True)
    got = 0
    for line in vm.stdout.splitlines():
        if line.startswith("{"):
            r = json.loads(line); got += 1
            results.append(r)
            if opt["json"]:
                print(line, flush=True)
            else:
                print(f"{r['fault']:24} {r['mode']:8} {'yes' if r['detected'] else 'no':4} "
                      f"{'-' if r['latency_cycles'] is None else r['latency_cycles']:>7} "
                      f"{'-' if r['latency_s'] is None else r['latency_s']:>7} {r['mode_entered']:12} "
                      f"{r['max_error_deg'] if r['max_error_deg'] is not None else '-':>8} {r['final_error_deg']:9.3f} "
                      f"{'yes' if r['recovered'] else 'no':4} {r['rows_lost']:4d}  "
                      f"{'ok' if r['ok'] else 'SHORT: ' + '; '.join(r['problems'])}", flush=True)
    if got == 0:
        results.append({"fault": "vcan-scenarios", "mode": "vcan", "ok": False,
                        "problems": [f"VM run gave no results (exit {vm.returncode}): " + (vm.stderr.strip().splitlines() or [""])[-1]]})
        print(f"fault-campaign: vcan scenarios did not run: exit {vm.returncode}: {vm.stderr.strip()[-300:]}", file=sys.stderr)
n_short = sum(1 for r in results if not r["ok"])
if opt["junit"]:
    from xml.sax.saxutils import escape, quoteattr
    cases = []
    for r in results:
        name = f"{r.get('mode', '?')}.{r['fault']}"
        body = "" if r["ok"] else f"<failure message={quoteattr('; '.join(r.get('problems', [])))}/>"
        info = escape(json.dumps(r))
        cases.append(f'  <testcase classname="fault_campaign" name={quoteattr(name)} time="{r.get("wall_s", 0)}">'
                     f"{body}<system-out>{info}</system-out></testcase>")
    os.makedirs(os.path.dirname(os.path.abspath(opt["junit"])), exist_ok=True)
    with open(opt["junit"], "w") as f:
        f.write('<?xml version="1.0" encoding="UTF-8"?>\n')
        f.write(f'<testsuite name="fault_campaign" tests="{len(results)}" failures="{n_short}">\n')
        f.write("\n".join(cases) + "\n</testsuite>\n")
if not opt["json"]:
    print(f"fault-campaign: {len(results)} scenarios, {len(results) - n_short} ok, {n_short} fell short")
sys.exit(1 if n_short else 0)
PY
