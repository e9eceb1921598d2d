"""Fault campaign: every fault against the real rig (tether-plant + tether-fw, joined by
tether-gw: controller on unix:ctl, plant on unix:plant), one table row per scenario: fault,
detected, detection latency (cycles, sim s), mode entered, max and final angle error, recovered,
telemetry rows lost.

    scripts/fault-campaign.sh [--mode lockstep|realtime|both] [--json] [--only a,b,...] [--quick]
                              [--out DIR] [--vcan] [--junit FILE] [--jobs N] [--law eq13|mintime]

--jobs N runs up to N lockstep scenarios at once (each its own gateway, plant, controller, bus
folder and control socket), after the fault-free baseline, which the others are measured
against; the table keeps the scenario order. Real-time scenarios always run one at a time: they
measure wall-clock behaviour and must not share the machine with another rig. Exit status: 0 when every scenario meets its expectation, 1 otherwise, 2 on bad arguments.
The maneuver is the paper's Fig. 6 (-82.82 -> -14.08 deg, zeta 1, wn 1.7e-4) at 10 s control
steps; faults start at t = 10000 s and are cleared at 13000 s (see docs/faults.md; with --law
mintime at 1000 s and 4000 s, during the shorter maneuver, see MINTIME_SHIFT_S). Missing
binaries are built in build/ first (rig.bins).

The scenarios are the table SCENARIOS below (data: validate() checks it). A scenario injects
its fault one of three ways: `inject` (a FaultInject frame pair scheduled through the gateway
at T_INJ and cleared at T_CLR), `rules` (gateway impairment rules), or `action` (a fault
script run once simulation time reaches T_INJ; the injection time is the sim_time_s of the
JSON line the script prints, see rig.faultline).
"""
import argparse
import atexit
import dataclasses
import json
import math
import os
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

from . import bins, faultline, junit
from .cli import Parser
from .procs import STDOUT, Launcher, terminate_on_sigterm
from .results import load_json, read_csv

PROGRAM = "fault-campaign"
SCRIPTS = os.path.join(bins.ROOT, "scripts")
BINARIES = ("tether-gw", "tether-canutil", "tether-fault", "tether-plant", "tether-fw")

PERIOD = 10.0
DURATION = 80000.0
T_INJ, T_CLR = 10000.0, 13000.0
TARGET, FROM, WN, ZETA = -14.08, -82.82, 1.7e-4, 1.0
LAW = "eq13"  # tether-fw --law (--law on the command line)
SCALE = 1800.0
STALL_S = 3.0
TOL_DEG = 0.1           # recovered: back in MANEUVER and within this of the fault-free run
SETS = ["--set", f"controller.period_s={PERIOD}", "--set", f"sensor.period_s={PERIOD}",
        "--set", f"plant.step_s={PERIOD}"]

MODES = ("lockstep", "realtime", "vcan")
RIDES = ("", "coast", "estimate")
EXPECTS = ("none", "detect", "undetectable", "attack")
DETECTORS = ("controller", "plant", "restart", "flags")
ACTIONS = ("spoof", "replay", "flood", "partition", "busdown", "cangw", "freeze", "kill", "cmdreplay",
           "forge", "forge-fault", "forge-digest")
WHO = ("plant", "fw")
AUTH_NODES = ("plant", "fw")
AUTH_REASONS = ("bad_mac", "stale_freshness", "missing_auth", "no_key", "unpaired_auth")
# Attack rows in lockstep: the gateway holds each SimStep (and its authenticator) PACE_MS of wall
# time from PACE_FROM_S to PACE_TO_S of simulation time, so that the attacker, a wall-clock
# process that reacts to the frames it sees, meets the rig at about real time x2000 instead of
# full lockstep speed (~10000 cycles/s, where its reaction would lag by tens of cycles and the
# result would be a race). Lockstep results do not depend on wall time: pacing alone changes no
# number (baseline-keys is paced too).
PACE_MS = 5.0
PACE_FROM_S, PACE_TO_S = T_INJ - 1000.0, T_INJ + 6000.0
CAPTURE_AGE_S = 6.0     # cmdreplay: the capture is this much older (wall) than the rig's start,
                        # beyond the receivers' 5 s freshness age (can/codec/secoc.hpp max_age_us)


@dataclass(frozen=True)
class Scenario:
    """One row of the campaign.

    modes: where it runs (lockstep, realtime, vcan; empty: listed but run nowhere).
    expect: "none" (baseline: nothing detected, clean), "detect" (must be detected and
      recover), "undetectable" (documented: must recover, detection not required).
    inject: tether-fault arguments (kind, values...) of a FaultInject pair at T_INJ / T_CLR.
    rules: tether-gw --rule texts.
    action: the fault script run at T_INJ (one of ACTIONS), with args; who: the node that
      freeze and kill act on (plant or fw), and whose side busdown takes down (default fw: the
      controller's bus).
    detector: who must notice: the controller (a fault flag or a mode change in its CSV), the
      plant (frames it rejected), restart (the plant saw the controller restart), or flags (a
      fault flag in the controller's CSV: a mode change an attacker commands is its effect,
      not a detection).
    keys: every rig node (tether-fw, tether-plant, and the genuine operator's tether-cmd) gets
      --key-file, a 0600 key file the campaign writes (SecOC, can/codec/secoc.hpp); the
      attacker's tools never do.
    expect "attack" (the attack rows, run once with keys off and once with keys on): the row
      states the measured, documented outcome and passes when the run shows it:
      detected (bool: a fault flag after the injection), effect (bool: max error beyond TOL_DEG
      of the fault-free run, or the run ended early), recovers (bool), rejects ((node, reason) pairs: that node's JSON
      summary counts auth rejections of that reason, "auth.rejected.<reason>" > 0) and outcome
      (the documented outcome in words, for the table in docs/faults.md).
    pace_ms: lockstep pacing around the injection (PACE_MS, see there), for attack rows (and the
             replay row, whose wall-clock recording would otherwise race the run).
    fw_exit: tether-fw's exit status the row documents (an attack row whose outcome is that
      tether-fw stops, e.g. 2 for a configuration mismatch); any other status is a problem.
    sets: SECTION.KEY=VALUE parameters for both processes of this row only, a fault present
      from the start (e.g. sensor.theta_bias_rad): the row's deviation is measured from t = 0.
    rides: the estimator's expected outcome (firmware/controller.hpp, "With the estimator"):
      "coast" (the sensor is isolated and the maneuver coasts on the prediction: the summary
      counts coasting time and the controller never enters SAFE after the injection),
      "estimate" (never SAFE after the injection; coasting not required), "" (no expectation).
    bound_deg / bound_rt_deg: the largest deviation from the fault-free run of the same mode
      (max_error_deg) the row allows in lockstep / real time (None: no bound); the issue's goals."""
    name: str
    modes: tuple
    expect: str = "detect"
    inject: tuple = ()
    rules: tuple = ()
    action: str = ""
    detector: str = "controller"
    who: str = ""
    args: tuple = ()
    keys: bool = False
    pace_ms: float = 0.0
    detected: object = None
    effect: object = None
    recovers: bool = True
    rejects: tuple = ()
    outcome: str = ""
    fw_exit: int = 0
    sets: tuple = ()
    rides: str = ""
    bound_deg: object = None
    bound_rt_deg: object = None


def attack(name, action, args, off, on):
    """An attack row pair, lockstep: name (keys off: today's behaviour) and name-keys (every
    rig node authenticates). off / on: the documented outcome fields (detected, effect,
    recovers, rejects, outcome) of each."""
    return (Scenario(name, LS, expect="attack", action=action, args=args, detector="flags", pace_ms=PACE_MS, **off),
            Scenario(name + "-keys", LS, expect="attack", action=action, args=args, detector="flags", keys=True,
                     pace_ms=PACE_MS, **on))


LS, RT, BOTH, VC, NOWHERE = ("lockstep",), ("realtime",), ("lockstep", "realtime"), ("vcan",), ()
# The fault-free path's angle at T_INJ: the critically damped error e0 (1 + wn t) exp(-wn t) gives
# -47.99 deg at 10000 s (the lockstep baseline's plant.csv: see docs/faults.md); a sensor stuck
# there shows no jump at its start, only the rate that reads 0 while the tether moves.
STUCK_PLAUSIBLE_DEG = -48.0
DRIFT_RAD_S = 1e-6   # sensor drift: 0.17 deg over the 3000 s fault window
_ti, _tc = f"{T_INJ:g}", f"{T_CLR:g}"

# Real time runs take DURATION / SCALE = 44 s of wall time each: the faults whose behaviour
# depends on wall-clock timing run there (BOTH / RT), the rest only in lockstep.
SCENARIOS = (
    Scenario("baseline", BOTH, expect="none"),
    # sensor and actuator faults: FaultInject through the gateway at T_INJ, cleared at T_CLR
    # The sensor rows' outcome with the estimator (the default): the fault is flagged, the
    # sensor isolated and the maneuver coasted on the prediction, never SAFE; bound_deg is the
    # issue's goal for the deviation from the fault-free path (docs/faults.md, "With the estimator")
    Scenario("sensor-stuck", LS, inject=("stuck", "--value-deg", "-60"), rides="coast", bound_deg=2.0),
    Scenario("sensor-hold", LS, inject=("hold",), rides="coast", bound_deg=1.0),
    Scenario("sensor-bias-10deg", LS, inject=("bias", "--value-deg", "10"), rides="coast", bound_deg=2.0),
    Scenario("sensor-bias-2deg", LS, expect="undetectable", inject=("bias", "--value-deg", "2"), rides="coast",
             bound_deg=2.0),
    Scenario("sensor-bias-0.01deg", LS, expect="undetectable", inject=("bias", "--value-deg", "0.01"),
             rides="estimate", bound_deg=1.0),
    Scenario("sensor-noise-0.01rad", LS, expect="undetectable", inject=("noise", "--value", "0.01"),
             rides="estimate", bound_deg=1.0),
    Scenario("sensor-noise-0.2rad", LS, inject=("noise", "--value", "0.2"), rides="coast", bound_deg=1.0),
    Scenario("sensor-nan", LS, inject=("nan",), rides="estimate", bound_deg=1.0),
    Scenario("sensor-range", LS, inject=("range", "--value", "10"), rides="estimate", bound_deg=1.0),
    Scenario("sensor-dropout", BOTH, inject=("dropout",), rides="coast", bound_deg=1.0, bound_rt_deg=2.0),
    # new sensor rows (lockstep, short): stuck at the angle the fault-free run has at T_INJ
    # (STUCK_PLAUSIBLE_DEG: no jump at its start) with zero rate; a slow drift (ramp) of
    # DRIFT_RAD_S; a 2 deg bias present from the start (never a step: undetectable by design,
    # estimated by the bias state)
    Scenario("sensor-stuck-plausible", LS, inject=("stuck", "--value-deg", f"{STUCK_PLAUSIBLE_DEG:g}"),
             rides="coast", bound_deg=2.0),
    Scenario("sensor-drift", LS, expect="undetectable", inject=("drift", "--value", f"{DRIFT_RAD_S:g}"),
             rides="coast", bound_deg=2.0),   # no threshold check sees a ramp; the FDI isolates it
    Scenario("sensor-bias-2deg-start", LS, expect="undetectable", sets=("sensor.theta_bias_rad=0.0349066",),
             rides="estimate", bound_deg=2.0),
    Scenario("actuator-stuck-150ohm", LS, inject=("res-stuck", "--value", "150")),
    Scenario("actuator-open", LS, inject=("res-open",)),
    # bus faults: gateway rules
    Scenario("drop-sensor-50pct", LS, rules=(f"drop id=0x110 p=0.5 n=20 from_s={_ti}",)),
    Scenario("drop-sensor-30pct", RT, rules=(f"drop id=0x110 p=0.3 from_s={_ti} to_s={_tc}",)),
    Scenario("drop-setpoint", LS, rules=(f"drop id=0x100 from_s={_ti} to_s={_tc}",)),
    Scenario("delay-sensor-20ms", BOTH, expect="undetectable",
             rules=(f"delay id=0x110/0x7FC ms=20 jitter_ms=5 from_s={_ti} to_s={T_INJ + 600:g}",)),
    Scenario("dup-sensor", LS, rules=(f"dup id=0x110 n=5 from_s={_ti}",)),
    Scenario("reorder-sensor", LS, expect="undetectable", rules=(f"reorder id=0x110 n=5 from_s={_ti}",)),
    Scenario("flip-sensor", LS, rules=(f"flip id=0x110 bits=1 n=5 from_s={_ti}",)),
    Scenario("flip-setpoint", LS, rules=(f"flip id=0x100 bits=1 n=5 from_s={_ti}",), detector="plant"),
    # fault scripts, run when simulation time reaches T_INJ
    Scenario("spoof-counter", LS, action="spoof", args=("--id", "110", "--counter-delta", "8", "--count", "3")),
    Scenario("spoof-data-id", LS, action="spoof",
             args=("--id", "110", "--counter-delta", "1", "--data-id", "E111", "--count", "3")),
    # paced like the attack rows: it records 0.3 s of wall time and replays 0.2 s later, which at
    # full lockstep speed can come after the run's end (then nothing is replayed into the rig)
    Scenario("replay-old-sensor", LS, action="replay", pace_ms=PACE_MS),
    # paced in lockstep: the flood lasts 2 s of wall time and starts when its tool sees the
    # injection; at full lockstep speed (the gateway forwards the flood in batches, so it no
    # longer slows the rig) the run could end before the flood does (then "not recovered")
    Scenario("flood-id0", BOTH, action="flood", args=("--duration-s", "2"), pace_ms=PACE_MS),
    Scenario("partition-5s", BOTH, action="partition", args=("--duration-s", "5")),
    Scenario("busdown-2s", LS, action="busdown", args=("--duration-s", "2")),
    # real time: the resumed plant integrates the 9000 s it missed piecewise, each setpoint from
    # its original time (plant/plant_node.hpp, "Arrival times"): the kernel queue holds the first
    # ~280 datagrams, the gateway's unix bus keeps the other ~3200 frames for the stopped plant
    # and re-sends them with their send times (can/bus/unix_bus.hpp, "Retention"), and the plant
    # publishes none of the past interval's samples. 0.458 / 5.231 / 0.386 / 0.453 / 0.453 deg
    # (median 0.453 of 5 runs, loaded host; the 5.2 one a SAFE 6000 s after the resume, setpoints
    # lost while tether-fw slipped 82 cycles; 22.07 before; docs/faults.md)
    Scenario("freeze-plant-5s", BOTH, action="freeze", who="plant", args=("--duration-s", "5"), rides="estimate",
             bound_rt_deg=2.0),
    Scenario("freeze-fw-5s", LS, action="freeze", who="fw", args=("--duration-s", "5")),
    # listed for --only's sake; runs in no mode (a plant restart is a real time scenario, and
    # real time runs only the wall-clock-dependent faults)
    Scenario("restart-plant", NOWHERE, action="kill", who="plant", args=("--duration-s", "1")),
    Scenario("restart-fw", BOTH, action="kill", who="fw", args=("--duration-s", "1"), detector="restart"),
    # vcan only (inside scripts/vcan-vm.sh, or natively where vcan0 exists)
    Scenario("vcan-baseline", VC, expect="none"),
    Scenario("vcan-busdown-5s", VC, action="busdown", args=("--duration-s", "5")),
    Scenario("vcan-busdown-plant-5s", VC, action="busdown", who="plant", args=("--duration-s", "5")),
    Scenario("vcan-cangw-flip", VC, action="cangw", args=("--duration-s", "3")),
    # attacks (see docs/faults.md, "Attacks and authentication"): the attacker sits on the
    # controller's bus (unix:ctl) without the key; each runs with keys off and with keys on
    Scenario("baseline-keys", LS, expect="none", keys=True, pace_ms=PACE_MS),
) + attack(
    # counter+1 takeover: a forged 0 Ohm setpoint right after each of 300 genuine ones
    "takeover-setpoint", "forge",
    ("--id", "100", "--counter-delta", "1", "--setpoint-ohm", "0", "--count", "300", "--timeout-s", "20"),
    off=dict(detected=True, effect=True, recovers=True, outcome=(
        "not prevented: the forged setpoints win (each genuine one is then a repeat); "
        "the actuator check flags it and enters SAFE, whose setpoints lose too, until "
        "the attacker stops; then it recovers")),
    on=dict(detected=False, effect=False, rejects=(("plant", "missing_auth"),), outcome=(
        "no effect: each forged setpoint waits for an authenticator that never comes "
        "and is dropped (missing_auth); the genuine one is released")),
) + attack(
    # a "mode safe" captured CAPTURE_AGE_S earlier (private bus), replayed onto the controller's bus
    "replay-command", "cmdreplay", ("mode", "safe"),
    off=dict(detected=False, effect=True, recovers=False, outcome=(
        "not detected: the replayed 'mode safe' is accepted; SAFE until the operator "
        "resumes (no recovery)")),
    on=dict(detected=False, effect=False, rejects=(("fw", "stale_freshness"),), outcome=(
        "no effect: its freshness value is older than the receiver's 5 s "
        "(stale_freshness)")),
) + attack(
    # FaultInject "actuator stuck open" from a node on the controller's bus, never cleared
    "forged-faultinject", "forge-fault", ("res-open",),
    off=dict(detected=True, effect=True, recovers=False, outcome=(
        "accepted: the plant opens the resistor; the actuator check flags it and enters "
        "SAFE; no recovery while the attacker leaves it")),
    on=dict(detected=False, effect=False, rejects=(("plant", "missing_auth"),), outcome=(
        "no effect: primer and command dropped without authenticator (missing_auth)")),
) + attack(
    # CRC-valid SensorTime frames far in the future (counters +1..+3) into the controller
    "forged-sensortime", "forge", ("--id", "112", "--counter-delta", "1", "--sim-time-s", "60000000", "--burst", "3"),
    off=dict(detected=True, effect=False, recovers=True, outcome=(
        "detected (time); the far-future time is neither accepted nor taken as the clock "
        "reference, and with the estimator the forged samples are missing samples coasted "
        "through (no SAFE, no effect); the genuine samples after them are plausible")),
    on=dict(detected=False, effect=False, rejects=(("fw", "missing_auth"),), outcome=(
        "no effect: the forged SensorTime frames wait for an authenticator that never "
        "comes and are dropped (missing_auth); the genuine samples are released")),
) + attack(
    # ConfigDigest frames saying the plant has 1 shared value (hash 0xBAD), from the controller's bus
    "forged-digest", "forge-digest", ("1", "0xBAD"),
    off=dict(detected=False, effect=True, recovers=False, fw_exit=2, outcome=(
        "denial of service: tether-fw takes the forged digest as the plant's, finds it differs "
        "and stops (exit 2, reason config); the maneuver is aborted")),
    on=dict(detected=False, effect=False, rejects=(("fw", "missing_auth"),), outcome=(
        "no effect: the forged digest frames wait for an authenticator that never comes and "
        "are dropped (missing_auth)")),
)
# --law mintime: the minimum-time maneuver from -82.82 deg is over in about 0.64 h (coast to
# about 2100 s, brake to about 2300 s), long before T_INJ, so every fault would meet a tether at
# rest on the target. With that law every time of the campaign (injection, clearing, the rules'
# from_s/to_s, the pacing window) moves by MINTIME_SHIFT_S, so the faults start at 1000 s, in
# the middle of the coast arc, and are cleared at 4000 s. The run keeps its length (DURATION: the
# wall-clock faults, e.g. replay-old-sensor's 2 s recording, need the rig still running after
# them). The expectations stay the same: each row then tests them on a moving tether. In real
# time a 5 s outage (partition, frozen plant, restart) is 9000 s of simulation, longer than the
# maneuver: the tether leaves any plan (it librates through +-180 deg on the held coast setpoint)
# and the law recovers it (blind hold, then a plan from the estimated state or a detumble first;
# firmware/controller.hpp, common/plan.hpp), so these rows keep their expectations too.
MINTIME_SHIFT_S = -9000.0
_EQ13_TIMES = (T_INJ, T_CLR, DURATION, PACE_FROM_S, PACE_TO_S)
# Real-time bounds that do not apply with --law mintime: a 5 s frozen plant is 9000 s of
# simulation at x1800, four times the whole min-time maneuver, from 1000 s in its coast arc. The
# controller cannot tell during the outage whether its commands reach the plant (a partition: they
# do not; a frozen plant: the bus keeps them and the plant applies them at their times on resume),
# and the law's blind hold (firmware/controller.hpp) repeats its last command, the choice that is
# right for both: the tether then librates under the held coast setpoint (~207 deg from the
# fault-free path) and is detumbled and re-planned after the resume. The row keeps its other
# expectations (no SAFE, recovered to the target); the 2 deg bound is Eq. 13's, whose Fig. 6
# maneuver is 14 h long.
MINTIME_NO_RT_BOUND = ("freeze-plant-5s",)


def retime_rule(rule, shift_s):
    """A gateway rule with its from_s / to_s moved by shift_s (other fields unchanged)."""
    out = []
    for tok in rule.split():
        key, eq, val = tok.partition("=")
        if eq and key in ("from_s", "to_s"):
            tok = f"{key}={float(val) + shift_s:g}"
        out.append(tok)
    return " ".join(out)


def use_law(law):
    """Sets the campaign's law and its times (see MINTIME_SHIFT_S); returns the scenario table
    for it."""
    global LAW, T_INJ, T_CLR, DURATION, PACE_FROM_S, PACE_TO_S
    LAW = law
    T_INJ, T_CLR, DURATION, PACE_FROM_S, PACE_TO_S = _EQ13_TIMES
    if law != "mintime":
        return SCENARIOS
    T_INJ, T_CLR = T_INJ + MINTIME_SHIFT_S, T_CLR + MINTIME_SHIFT_S
    PACE_FROM_S, PACE_TO_S = PACE_FROM_S + MINTIME_SHIFT_S, PACE_TO_S + MINTIME_SHIFT_S
    return tuple(dataclasses.replace(s, rules=tuple(retime_rule(r, MINTIME_SHIFT_S) for r in s.rules),
                                     bound_rt_deg=None if s.name in MINTIME_NO_RT_BOUND else s.bound_rt_deg)
                 for s in SCENARIOS)


QUICK = ("baseline", "sensor-stuck", "flip-sensor")
BASELINES = ("baseline", "vcan-baseline")   # the fault-free runs the others are measured against


def validate(scenarios):
    """The table's problems (texts); empty when it is well formed."""
    problems = []
    seen = set()
    for s in scenarios:
        if s.name in seen:
            problems.append(f"{s.name}: listed twice")
        seen.add(s.name)
        if not isinstance(s.modes, tuple) or any(m not in MODES for m in s.modes) or len(set(s.modes)) != len(s.modes):
            problems.append(f"{s.name}: modes {s.modes!r} not a tuple of distinct {MODES}")
        if s.expect not in EXPECTS:
            problems.append(f"{s.name}: expect {s.expect!r} not one of {EXPECTS}")
        if s.detector not in DETECTORS:
            problems.append(f"{s.name}: detector {s.detector!r} not one of {DETECTORS}")
        ways = [w for w in ("inject", "rules", "action", "sets") if getattr(s, w)]
        if len(ways) > 1:
            problems.append(f"{s.name}: more than one way of injecting ({', '.join(ways)})")
        if s.expect == "none" and ways:
            problems.append(f"{s.name}: a baseline injects nothing")
        if s.expect != "none" and not ways:
            problems.append(f"{s.name}: injects nothing")
        if s.action and s.action not in ACTIONS:
            problems.append(f"{s.name}: action {s.action!r} not one of {ACTIONS}")
        if s.action in ("freeze", "kill") and s.who not in WHO:
            problems.append(f"{s.name}: {s.action} needs who in {WHO}")
        if s.action == "busdown" and s.who and s.who not in WHO:
            problems.append(f"{s.name}: busdown's who must be one of {WHO}")
        if s.action not in ("freeze", "kill", "busdown") and s.who:
            problems.append(f"{s.name}: who is only for freeze, kill and busdown")
        if s.args and not s.action:
            problems.append(f"{s.name}: args are only for actions")
        if not all(isinstance(a, str) for a in s.inject + s.rules + s.args):
            problems.append(f"{s.name}: inject, rules and args must be texts")
        if "vcan" in s.modes and len(s.modes) > 1:
            problems.append(f"{s.name}: vcan scenarios run only in vcan mode")
        if s.action == "cangw" and s.modes != VC:
            problems.append(f"{s.name}: cangw needs the vcan mode")
        attack_fields = s.detected is not None or s.effect is not None or s.rejects or s.outcome
        if s.expect == "attack":
            if not isinstance(s.detected, bool) or not isinstance(s.effect, bool) or not isinstance(s.recovers, bool):
                problems.append(f"{s.name}: an attack row states detected, effect and recovers (bools)")
            if not s.outcome:
                problems.append(f"{s.name}: an attack row states its outcome")
            if s.keys and not s.effect and not s.rejects:
                problems.append(f"{s.name}: keys on without effect must name the rejections that show it")
        elif attack_fields:
            problems.append(f"{s.name}: detected, effect, rejects and outcome are only for attack rows")
        for pair in s.rejects:
            if (not isinstance(pair, tuple) or len(pair) != 2 or pair[0] not in AUTH_NODES
                    or pair[1] not in AUTH_REASONS):
                problems.append(f"{s.name}: rejects {pair!r} not a (node in {AUTH_NODES}, reason in {AUTH_REASONS})")
        if s.pace_ms and ((s.expect not in ("attack", "none") and s.action not in ("replay", "flood"))
                          or "lockstep" not in s.modes or s.rules):
            problems.append(f"{s.name}: pace_ms is for lockstep attack rows (and their baseline), the "
                            "replay and flood rows, without rules")
        if s.rejects and not s.keys:
            problems.append(f"{s.name}: rejections are counted only with keys")
        if s.fw_exit and s.expect != "attack":
            problems.append(f"{s.name}: fw_exit is only for attack rows")
        if s.rides not in RIDES:
            problems.append(f"{s.name}: rides {s.rides!r} not one of {RIDES}")
        for f in ("bound_deg", "bound_rt_deg"):
            v = getattr(s, f)
            if v is not None and not (isinstance(v, (int, float)) and v > 0):
                problems.append(f"{s.name}: {f} must be a positive number of degrees")
        if s.bound_deg is not None and "lockstep" not in s.modes:
            problems.append(f"{s.name}: bound_deg is the lockstep bound, the row does not run there")
        if s.bound_rt_deg is not None and "realtime" not in s.modes:
            problems.append(f"{s.name}: bound_rt_deg is the real time bound, the row does not run there")
        if not all(isinstance(a, str) and "=" in a for a in s.sets):
            problems.append(f"{s.name}: sets are SECTION.KEY=VALUE texts")
    for q in QUICK:
        if q not in seen:
            problems.append(f"quick scenario {q} is not in the table")
    return problems


def select(scenarios, quick=False, only=None):
    """The scenarios to run: the quick subset, or those named in only (plus the baseline).
    Raises ValueError for unknown names in only."""
    sc = list(scenarios)
    if quick:
        sc = [s for s in sc if s.name in QUICK]
    if only:
        unknown = set(only) - {s.name for s in sc}
        if unknown:
            raise ValueError(f"unknown scenario(s): {', '.join(sorted(unknown))}")
        sc = [s for s in sc if s.name in only or s.name == "baseline"]
    return sc


# ---- talking to the gateway ---------------------------------------------------------------
class Rig:
    """The binaries and where a campaign writes."""

    def __init__(self, binaries, out):
        self.bin = binaries
        self.out = out

    def fault_frames(self, *fault):
        out = subprocess.run([self.bin["tether-fault"], "--print", *fault], check=True,
                             capture_output=True, text=True).stdout
        # the frames (ID#DATA); a JSON line of the tool, if any, is not one
        return [w for line in out.splitlines() if not line.lstrip().startswith("{")
                for w in line.split() if "#" in w]

    def at(self, t, *fault):   # scheduled FaultInject frames (primer + command) towards the plant
        return [f"{t:g} ab {fr}" for fr in self.fault_frames(*fault)]

    def gw_stats(self, sock):
        r = subprocess.run([self.bin["tether-gw"], "ctl", sock, "stats"], capture_output=True, text=True)
        d = {}
        for tok in r.stdout.split()[1:]:
            k, _, v = tok.partition("=")
            d[k] = v
        return d

    def wait_sim(self, sock, t, deadline, dead=lambda: None):
        """Waits until the gateway's clock reaches t: that time, or None at the deadline or as
        soon as dead() names a rig process that exited (a run that never started)."""
        while time.monotonic() < deadline and not _STOP.is_set():
            if dead():
                return None
            s = self.gw_stats(sock)
            if s and float(s.get("sim_t", "-1")) >= t:
                return float(s["sim_t"])
            time.sleep(0.005)
        return None


def fault_command(s, ctl_bus, plant_bus, sock, d, plant_cmd, fw_cmd, rig_bin=None):
    """The fault script's command line for an action scenario (rig_bin(name): a binary's path)."""
    kind = s.action
    if kind in ("spoof", "replay", "flood", "forge"):
        cmd = [os.path.join(SCRIPTS, f"fault-{kind}.sh"), "--bus", ctl_bus, *s.args]
        if kind == "replay":
            cmd += ["--record-s", "0.3", "--wait-s", "0.2", "--id", "110"]
    elif kind == "cmdreplay":   # the capture run() made before the rig started
        cmd = [os.path.join(SCRIPTS, "fault-replay.sh"), "--bus", ctl_bus, "--log", os.path.join(d, "captured.log"),
               "--wait-s", "0", "--gap-ms", "0"]
    elif kind == "forge-digest":   # CRC-valid ConfigDigest frames sent from the controller's bus, no key
        cmd = [rig_bin("tether-canutil"), "send", ctl_bus, *forged_digest_frames(*(int(a, 0) for a in s.args))]
    elif kind == "forge-fault":   # tether-fault from a node on the controller's bus, without the key,
        cmd = [rig_bin("tether-fault"), "--bus", ctl_bus, *s.args]   # never cleared (its JSON line: no sim time)
    elif kind == "partition":
        cmd = [os.path.join(SCRIPTS, "fault-partition.sh"), "--gw", sock, *s.args]
    elif kind == "busdown":
        bus = plant_bus if s.who == "plant" else ctl_bus
        cmd = [os.path.join(SCRIPTS, "fault-busdown.sh"), "--bus", bus, "--gw", sock, *s.args]
    elif kind == "cangw":   # kernel gateway: a second, bit-flipping route of 0x110 to the controller
        cmd = [os.path.join(SCRIPTS, "fault-flip.sh"), "--cangw", plant_bus, ctl_bus, "--id", "110",
               "--byte", "3", "--mask", "01", "--gw", sock, *s.args]
    elif kind == "freeze":
        cmd = [os.path.join(SCRIPTS, "fault-node.sh"), "freeze", "--pid-file", os.path.join(d, s.who + ".pid"),
               "--expect", "tether-" + s.who, "--gw", sock, *s.args]
    elif kind == "kill":
        base = plant_cmd if s.who == "plant" else fw_cmd
        extra = ["--csv", os.path.join(d, s.who + "2.csv"), "--json-summary", os.path.join(d, s.who + "2.json")]
        rc = shlex.join(base + extra) + f" >{shlex.quote(os.path.join(d, s.who + '2.log'))} 2>&1"
        cmd = [os.path.join(SCRIPTS, "fault-node.sh"), "kill", "--pid-file", os.path.join(d, s.who + ".pid"),
               "--expect", "tether-" + s.who, "--gw", sock, "--restart-cmd", "exec " + rc, *s.args]
    else:
        raise ValueError(f"unknown action {kind}")
    return cmd


def _crc8_j1850(data):
    crc = 0xFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


CONFIG_DIGEST_ID, CONFIG_DIGEST_DATA_ID = 0x500, 0xE500   # can/codec/catalogue.hpp


def forged_digest_frames(count, item_hash):
    """An attacker's ConfigDigest 0x500 frames (cansend syntax) saying the plant's configuration
    has `count` shared values, value 0 hashing to `item_hash`: one frame per alive counter 0..15
    (the attacker does not know the receiver's counter: some of them are in sequence), each
    with a valid E2E CRC over the frame's data ID (catalogue layout: counter bits 8..11,
    item_index 12..19, item_count 20..27, item_hash 28..59)."""
    frames = []
    for counter in range(16):
        v = (counter << 8) | (0 << 12) | ((count & 0xFF) << 20) | ((item_hash & 0xFFFFFFFF) << 28)
        data = bytearray(v.to_bytes(8, "little"))
        data[0] = _crc8_j1850(bytes([CONFIG_DIGEST_DATA_ID & 0xFF, CONFIG_DIGEST_DATA_ID >> 8]) + bytes(data[1:]))
        frames.append(f"{CONFIG_DIGEST_ID:03X}#{data.hex().upper()}")
    return frames


def run_fault_script(rig, cmd, sock, env, log_path, t_inj):
    """Runs a fault script to its end, its output into log_path. Returns (injection time,
    exit status): the sim_time_s of the script's JSON line, or the gateway's clock read when
    that line arrived if the script could not know the time; t_inj when it printed none."""
    with open(log_path, "w") as flog:
        flog.write(" ".join(cmd) + "\n")
        flog.flush()
        fp = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
        try:
            marked = False
            for line in fp.stdout:
                flog.write(line)
                flog.flush()
                rec = faultline.parse(line)
                if rec is None or marked:
                    continue
                marked = True
                t = faultline.injection_time(rec)
                if t is None:
                    st = rig.gw_stats(sock)
                    if st:
                        t = float(st.get("sim_t", t_inj))
                if t is not None:
                    t_inj = t
            fp.wait(timeout=60)
        finally:
            if fp.poll() is None:   # interrupted: the script's trap undoes its fault
                fp.terminate()
                try:
                    fp.wait(10)
                except subprocess.TimeoutExpired:
                    fp.kill()
                    fp.wait()
    return t_inj, fp.returncode


def pace_rules(s):
    """The gateway rule that paces lockstep for s (none without pace_ms): SimStep and its
    authenticator (0x120/0x121) held pace_ms of wall time each. Lockstep only (the caller)."""
    if not s.pace_ms:
        return ()
    return (f"delay id=0x120/0x7FE ms={s.pace_ms:g} from_s={PACE_FROM_S:g} to_s={PACE_TO_S:g}",)


def write_key_file(path):
    """A fresh AES-128 key for every protected frame, mode 0600 (the nodes refuse any other)."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(f"# written by {PROGRAM} for one scenario\n* {os.urandom(16).hex()}\n")


def capture_command(s, d, env, key):
    """cmdreplay: the operator's command (s.args), signed when key, captured on a private bus into
    d/captured.log; then waits until it is CAPTURE_AGE_S old."""
    t0 = time.monotonic()
    cmd = [os.path.join(SCRIPTS, "fault-cmdcapture.sh"), "--log", os.path.join(d, "captured.log")]
    if key:
        cmd += ["--key-file", key]
    with open(os.path.join(d, "capture.log"), "w") as flog:
        subprocess.run(cmd + list(s.args), stdout=flog, stderr=STDOUT, env=env, check=True, timeout=30)
    time.sleep(max(0.0, CAPTURE_AGE_S - (time.monotonic() - t0)))


_BUS_DIRS = []
_STOP = threading.Event()   # set on Ctrl-C/SIGTERM: scenarios running in worker threads wind down


def _remove_bus_dirs():
    for b in _BUS_DIRS:
        shutil.rmtree(b, ignore_errors=True)


atexit.register(_remove_bus_dirs)


def short_bus_dir():
    """A fresh private (0700) bus folder with a short path. AF_UNIX socket paths are limited to
    107 bytes: under the scenario's output folder (a deep clone, build-asan/, a long scenario
    name and a 6-digit pid) they did not fit, and the plant refused to start."""
    b = tempfile.mkdtemp(prefix="tcamp-", dir="/tmp")
    _BUS_DIRS.append(b)
    return b


def run(rig, s, mode, base, variant=None):
    """One scenario in one mode. variant: (name, sets) of a before/after comparison run
    (--before-after): its own output folder and extra parameters for both processes."""
    ctl_bus, plant_bus = ("vcan0", "vcan1") if mode == "vcan" else ("unix:ctl", "unix:plant")
    row_sets = [a for kv in (*s.sets, *(variant[1] if variant else ())) for a in ("--set", kv)]
    d = os.path.join(rig.out, mode if not variant else f"{mode}-{variant[0]}", s.name)
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(d)
    env = dict(os.environ, TETHER_BUS_DIR=short_bus_dir(),
               TETHER_BIN_DIR=os.path.dirname(os.path.dirname(os.path.dirname(rig.bin["tether-gw"]))))
    timing = ["--lockstep"] if mode in ("lockstep", "vcan") else ["--time-scale", f"{SCALE:g}"]
    # the control socket lives in /tmp: AF_UNIX sockets cannot be bound on the VM's 9p mounts
    sock = f"/tmp/fault-campaign-{os.getpid()}-{mode}-{s.name}.sock"
    key = None
    if s.keys:
        key = os.path.join(d, "keys.txt")
        write_key_file(key)
    keyed = ["--key-file", key] if key else []
    if s.action == "cmdreplay":
        capture_command(s, d, env, key)
    at = []
    if s.inject:
        at = rig.at(T_INJ, *s.inject) + rig.at(T_CLR, s.inject[0], "--clear")
    with Launcher(env) as L:
        def start(name, cmd):
            return L.start(name, cmd, stdout=os.path.join(d, name + ".log"), stderr=STDOUT,
                           pid_file=os.path.join(d, name + ".pid"))
        gw_cmd = [rig.bin["tether-gw"], "--a", ctl_bus, "--b", plant_bus, "--control", sock,
                  "--json-summary", os.path.join(d, "gw.json")]
        for r in s.rules + (pace_rules(s) if mode == "lockstep" else ()):
            gw_cmd += ["--rule", r]
        for a in at:
            gw_cmd += ["--at", a]
        start("gw", gw_cmd)
        time.sleep(0.15)
        plant_cmd = [rig.bin["tether-plant"], "--bus", plant_bus, *timing, "--from", str(FROM),
                     "--duration-s", f"{DURATION:g}", *SETS, *row_sets, *keyed]
        start("plant", plant_cmd + ["--csv", os.path.join(d, "plant.csv"), "--json-summary", os.path.join(d, "plant.json")])
        time.sleep(0.15)
        fw_cmd = [rig.bin["tether-fw"], "--bus", ctl_bus, *timing, "--target", str(TARGET), "--wn", str(WN),
                  "--zeta", str(ZETA), "--mode", "maneuver", "--law", LAW, "--duration-s", f"{DURATION:g}", *SETS, *row_sets, *keyed]
        start("fw", fw_cmd + ["--csv", os.path.join(d, "fw.csv"), "--json-summary", os.path.join(d, "fw.json")])
        wall0 = time.monotonic()
        limit = wall0 + (120 if mode == "lockstep" else 400 if mode == "vcan" else DURATION / SCALE + 60)
        t_inj = 0.0 if s.sets else T_INJ   # a configured fault is there from the start
        notes, notes_info = [], []
        restarted = {s.who} if s.action == "kill" else set()
        def dead():
            return next((n for n in ("gw", "plant", "fw") if not L.alive(n)), None)
        if s.action:
            got = rig.wait_sim(sock, T_INJ, limit, dead)
            if got is None:
                gone = dead()
                notes.append(f"tether-{gone} exited before the injection time (see {gone}.log)" if gone
                             else "never reached the injection time")
            else:
                cmd = fault_command(s, ctl_bus, plant_bus, sock, d, plant_cmd, fw_cmd, rig.bin.get)
                t_inj, rc = run_fault_script(rig, cmd, sock, env, os.path.join(d, "fault.log"), got)
                if rc != 0:
                    notes.append(f"fault script exit {rc}")
        # Lockstep stall guard: while the sensor is invalid the controller does not step the
        # plant, so simulation time never reaches T_CLR and the scheduled clear never fires. If
        # time stands still inside the fault window for STALL_S wall seconds, the campaign sends
        # the clearing frames itself (straight onto the plant's bus) and says so.
        clear_frames = [a.split()[2] for a in at if float(a.split()[0]) >= T_CLR]
        last_t, since, cleared_at = None, time.monotonic(), None
        while L.alive("fw") and time.monotonic() < limit and not _STOP.is_set():
            time.sleep(0.05)
            if not clear_frames and not cleared_at:
                continue
            st = rig.gw_stats(sock)
            t = float(st.get("sim_t", "-1")) if st else -1
            if t != last_t:
                last_t, since = t, time.monotonic()
            elif clear_frames and T_INJ <= t < T_CLR and time.monotonic() - since > STALL_S:
                subprocess.run([rig.bin["tether-canutil"], "send", plant_bus, *clear_frames], env=env,
                               capture_output=True, timeout=10)
                notes_info.append(f"lockstep stalled at t={t:g} s (no valid sample): fault cleared after {STALL_S:g} s wall")
                clear_frames = []
                cleared_at = time.monotonic()
            if (not clear_frames and cleared_at and time.monotonic() - since > 2 * STALL_S
                    and time.monotonic() - cleared_at > 2 * STALL_S):
                notes.append(f"lockstep deadlock at t={t:g} s: still no valid sample {2 * STALL_S:g} s after the fault was cleared")
                break
        stalled = False
        if L.alive("fw"):
            stalled = True
            if not any("deadlock" in n for n in notes):
                notes.append("run did not finish in time (stopped)")
        fw_rc = L.returncode("fw") if "fw" not in restarted else 0
        # stop everyone else (SIGINT: clean stop, files flushed)
        for name in L.stop(["fw", "plant", "gw"], sig=signal.SIGINT, timeout_s=10):
            notes.append(f"{name} needed SIGKILL")
        if "fw" not in restarted and fw_rc is not None and fw_rc != s.fw_exit:
            notes.append(f"tether-fw exit {fw_rc}" + (f", documented {s.fw_exit}" if s.fw_exit else ""))
        if "plant" not in restarted and L.returncode("plant") not in (0, -2, 130):
            notes.append(f"tether-plant exit {L.returncode('plant')}")
    wall = time.monotonic() - wall0
    r = analyse(s, mode, d, t_inj, stalled, notes, wall, base)
    r["notes"] = notes_info
    return r


def analyse(s, mode, d, t_inj, stalled, notes, wall, base):
    """The scenario's result row from the files in d. base: {t_s: theta_deg} of the fault-free
    run of the same mode (None for the baseline itself)."""
    fw = read_csv(os.path.join(d, "fw.csv")) + read_csv(os.path.join(d, "fw2.csv"))
    plant = read_csv(os.path.join(d, "plant.csv"))
    plant2 = read_csv(os.path.join(d, "plant2.csv"))
    res = {"fault": s.name, "mode": mode, "expect": s.expect, "t_inject_s": round(t_inj, 3)}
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
    started = not s.sets   # a fault present from the start: the boot's BOOT/STANDBY rows are no detection
    # A wall-clock action's injection time is the gateway's clock once the fault is in place: the
    # cycle that sees it can map one period earlier (its t_s is the last sample received).
    slack = PERIOD if s.action else 0.0
    for r in fw:
        t = row_time(r)
        if t + slack + 1e-6 < t_inj:
            continue
        if not started:
            started = r["mode"] == "maneuver"
            if not started:
                continue
        if int(r["fault_flags"]) != 0 or (s.detector != "flags" and r["mode"] not in ("maneuver",)):
            det, det_t = r, t
            break
    if s.detector == "plant":   # a corrupted setpoint is the plant's to reject
        pj = load_json(os.path.join(d, "plant.json"))
        rej = pj.get("rejected", {}) if pj else {}
        n = sum(int(v) for v in rej.values()) if isinstance(rej, dict) else 0
        res["detected"] = n > 0
        res["detector"] = f"plant rejected {n} frames"
        res["latency_cycles"] = 0 if n > 0 else None
        res["latency_s"] = 0.0 if n > 0 else None
        res["mode_entered"] = "maneuver"
    elif s.detector == "restart":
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
        if s.detector == "flags":   # the mode an attacker commands shows even when nothing is flagged
            res["mode_entered"] = next((r["mode"] for r in fw if row_time(r) + 1e-6 >= t_inj
                                        and r["mode"] != "maneuver"), "maneuver")
        res["fault_flags"] = int(det["fault_flags"]) if det else 0
    # angle errors from the plant's truth against the fault-free run of the same mode
    truth = [(float(r["t_s"]), float(r["theta_deg"])) for r in plant + plant2]
    final = truth[-1] if truth else (0.0, float("nan"))
    res["final_t_s"] = final[0]
    res["final_error_deg"] = round(abs(final[1] - TARGET), 4)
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
    # the estimator's outcome: SAFE after the injection, coasting time (tether-fw's summary)
    res["safe_after_fault"] = any(r["mode"] == "safe" for r in fw if row_time(r) + 1e-6 >= t_inj)
    fj = load_json(os.path.join(d, "fw.json")) or {}
    est = fj.get("estimator") if isinstance(fj.get("estimator"), dict) else None
    res["coast_s"] = float(est.get("coast_s", 0.0)) if est else None
    res["bound_deg"] = s.bound_rt_deg if mode == "realtime" else s.bound_deg
    res["keys"] = s.keys
    if s.keys or s.expect == "attack":
        res.update(auth_summary(d))
    res["ok"], res["problems"] = judge(s.expect, res, notes, bool(truth and fw), bad_cmd, lost)
    res["problems"] += judge_ride(s.rides, res)
    # lockstep results do not depend on wall time, keys or pacing: a fault-free lockstep row
    # (baseline-keys) is the baseline's run to the printed digit
    if s.expect == "none" and base is not None and mode == "lockstep" and res.get("max_error_deg") != 0.0:
        res["problems"].append(f"fault-free but {res.get('max_error_deg')} deg from the baseline")
    res["ok"] = not res["problems"]
    if s.expect == "attack":
        res["problems"] = judge_attack(s, res)
        res["ok"] = not res["problems"]
    return res


def auth_summary(d):
    """What the nodes' JSON summaries say about authentication and bus load: auth_rejected
    {node: {reason: n}} (nodes without keys: absent), auth_verified {node: n}, and
    frames_per_cycle, the frames on the rig's buses per control cycle (what the controller and
    the plant sent, from the gateway's receive counters of its two ports, over the controller's
    cycles)."""
    out = {"auth_rejected": {}, "auth_verified": {}}
    for node, name in (("plant", "plant.json"), ("fw", "fw.json")):
        j = load_json(os.path.join(d, name)) or {}
        a = j.get("auth")
        if isinstance(a, dict):
            out["auth_rejected"][node] = {k: int(v) for k, v in (a.get("rejected") or {}).items()}
            out["auth_verified"][node] = int(a.get("verified", 0))
    fj = load_json(os.path.join(d, "fw.json")) or {}
    gj = load_json(os.path.join(d, "gw.json")) or {}
    cycles = int(fj.get("cycles", 0) or 0)
    rx = sum(int(v) for k, v in gj.items() if k in GW_RX_KEYS and isinstance(v, (int, float)))
    out["frames_per_cycle"] = round(rx / cycles, 3) if cycles and rx else None
    return out


GW_RX_KEYS = ("rx_ab", "rx_ba")   # tether-gw's --json-summary: frames received on each port


def judge_attack(s, res):
    """The problems of an attack row: where the run differs from the row's documented outcome."""
    # the general rules' crash, telemetry and setpoint checks stay; detection and recovery are
    # judged against the documented outcome instead
    short = [p for p in res["problems"] if p not in ("not detected", "not recovered")]
    if res["detected"] != s.detected:
        short.append(f"detected {res['detected']}, documented {s.detected}")
    err = res.get("max_error_deg")
    ended_early = res.get("final_t_s", 0.0) < DURATION - PERIOD - 1e-6   # e.g. the controller's run ended
    effect = err is None or err > TOL_DEG or ended_early
    if effect != s.effect:
        short.append(f"max error {err} deg: effect {effect}, documented {s.effect}")
    if res["recovered"] != s.recovers:
        short.append(f"recovered {res['recovered']}, documented {s.recovers}")
    for node, reason in s.rejects:
        n = res.get("auth_rejected", {}).get(node, {}).get(reason, 0)
        if n <= 0:
            short.append(f"{node} counted no {reason} rejection")
    return short


def judge(expect, res, notes, have_telemetry, bad_cmd, lost):
    """(ok, problems): the pass / fall-short rules of a result row."""
    short = list(notes)
    if not have_telemetry:
        short.append("no telemetry")
    if bad_cmd:
        short.append(f"{bad_cmd} invalid setpoints")
    if expect == "detect" and not res["detected"]:
        short.append("not detected")
    if expect != "none" and not res["recovered"]:
        short.append("not recovered")
    if expect == "none" and (res["detected"] or not res["recovered"]):
        short.append("baseline not clean")
    if lost:
        short.append(f"{lost} rows lost")
    return not short, short


def judge_ride(rides, res):
    """The problems of a row against the estimator's expected outcome (Scenario.rides) and its
    deviation bound (res["bound_deg"], the mode's)."""
    short = []
    if rides and res.get("coast_s") is None:
        short.append("no estimator in tether-fw's summary (estimator.enabled=0?)")
    elif rides:
        if res.get("safe_after_fault"):
            short.append("entered SAFE (expected: ridden through on the estimate)")
        if rides == "coast" and not res["coast_s"] > 0:
            short.append("never coasted (expected: isolated, coasting)")
    bound, err = res.get("bound_deg"), res.get("max_error_deg")
    if bound is not None and (err is None or err > bound):
        short.append(f"max error {err} deg above the bound {bound:g} deg")
    return short


# ---- output -------------------------------------------------------------------------------
HEADER = (f"{'fault':24} {'mode':8} {'det':4} {'lat_cyc':>7} {'lat_s':>7} {'mode_entered':12} {'max_err':>8} "
          f"{'final_err':>9} {'rec':4} {'lost':>4}  result")


def _cell(v, fmt):
    return format("-", ">" + fmt.rstrip("dfe").split(".")[0]) if v is None else format(v, fmt)


def verdict(r):
    return "ok" if r["ok"] else "SHORT: " + "; ".join(r["problems"])


def auth_note(r):
    """The table's note on a row with keys: the rejections counted and the bus load."""
    if not r.get("keys"):
        return ""
    rej = [f"{node} {k}={v}" for node, reasons in sorted(r.get("auth_rejected", {}).items())
           for k, v in reasons.items() if v]
    fpc = r.get("frames_per_cycle")
    return (f"  [keys: rejected {', '.join(rej) or 'none'}; "
            f"{'-' if fpc is None else format(fpc, '.2f')} frames/cycle]")


def table_row(r):
    """One table line of a result row run here."""
    return (f"{r['fault']:24} {r['mode']:8} {'yes' if r['detected'] else 'no':4} {_cell(r['latency_cycles'], '7d')} "
            f"{_cell(r['latency_s'], '7.0f')} {r['mode_entered']:12} {_cell(r['max_error_deg'], '8.3f')} "
            f"{_cell(r['final_error_deg'], '9.3f')} {'yes' if r['recovered'] else 'no':4} {r['rows_lost']:4d}  "
            f"{verdict(r)}{auth_note(r)}")


def vm_table_row(r):
    """One table line of a result row read back from the VM's JSON."""
    return (f"{r['fault']:24} {r['mode']:8} {'yes' if r['detected'] else 'no':4} "
            f"{'-' if r['latency_cycles'] is None else r['latency_cycles']:>7} "
            f"{'-' if r['latency_s'] is None else r['latency_s']:>7} {r['mode_entered']:12} "
            f"{r['max_error_deg'] if r['max_error_deg'] is not None else '-':>8} {r['final_error_deg']:9.3f} "
            f"{'yes' if r['recovered'] else 'no':4} {r['rows_lost']:4d}  {verdict(r)}")


def error_row(name, mode, e):
    """The row of a scenario that the campaign itself could not run."""
    return {"fault": name, "mode": mode, "ok": False, "detected": False, "latency_cycles": None,
            "latency_s": None, "mode_entered": "-", "max_error_deg": None, "final_error_deg": float("nan"),
            "recovered": False, "rows_lost": 0, "problems": [f"campaign error: {type(e).__name__}: {e}"]}


def junit_cases(results):
    return [{"classname": "fault_campaign", "name": f"{r.get('mode', '?')}.{r['fault']}",
             "time_s": r.get("wall_s", 0), "failure": None if r["ok"] else "; ".join(r.get("problems", [])),
             "system_out": json.dumps(r)} for r in results]


# ---- command line -------------------------------------------------------------------------
def parse_args(argv):
    ap = Parser(PROGRAM, prog="scripts/fault-campaign.sh", description=__doc__.split("\n\n")[0])
    ap.add_argument("--mode", default="both", choices=("lockstep", "realtime", "both", "vcan"),
                    help="lockstep (deterministic), realtime (time scale x1800), both (default); vcan: the "
                         "vcan-only scenarios on vcan0/vcan1")
    ap.add_argument("--json", action="store_true",
                    help="one JSON object per scenario (fault, detected, latency_cycles, recovered, "
                         "final_error_deg, rows_lost, ...) instead of the table")
    ap.add_argument("--only", type=lambda v: v.split(","), help="only these scenarios (comma separated; "
                    "the baseline always runs)")
    ap.add_argument("--quick", action="store_true", help="a small subset in lockstep (the ctest test)")
    ap.add_argument("--out", help="output folder (default build/fault-campaign, or build-faults/... when it exists)")
    ap.add_argument("--vcan", action="store_true",
                    help="also run the vcan-only scenarios (ip link down/up, cangw bit flips) inside "
                         "scripts/vcan-vm.sh (or natively where vcan0 exists)")
    ap.add_argument("--junit", metavar="FILE", help="also write JUnit XML to FILE (one test case per scenario)")
    ap.add_argument("--jobs", type=_positive_int, default=1, metavar="N",
                    help="run up to N lockstep scenarios at once, after the baseline (default 1; real-time "
                         "scenarios always one at a time)")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="passed to tether-fw and tether-plant in every scenario, e.g. estimator.enabled=1 "
                         "(the expected outcomes stay today's: rows whose detection or mode it changes fall short)")
    ap.add_argument("--before-after", action="store_true",
                    help="lockstep only: run the selected rows twice, with estimator.enabled=0 (before) and "
                         "with the defaults (after), and print the max deviation of each from its own "
                         "fault-free run side by side (a markdown table, docs/faults.md)")
    ap.add_argument("--law", default="eq13", choices=("eq13", "mintime"),
                    help="the controller's law in MANEUVER (tether-fw --law; default eq13)")
    return ap.parse_args(argv)


def _positive_int(v):
    try:
        n = int(v)
    except ValueError:
        n = 0
    if not 1 <= n <= 16:
        raise argparse.ArgumentTypeError(f"must be an integer from 1 to 16, got '{v}'")
    return n


def main(argv=None):
    opt = parse_args(sys.argv[1:] if argv is None else argv)
    for kv in opt.set:
        if "=" not in kv or kv.startswith("="):
            print(f"{PROGRAM}: error: --set '{kv}' is not SECTION.KEY=VALUE", file=sys.stderr)
            return 2
        SETS.extend(["--set", kv])
    scenarios = use_law(opt.law)
    problems = validate(scenarios)
    if problems:
        print(f"{PROGRAM}: scenario table: " + "; ".join(problems), file=sys.stderr)
        return 2
    root = bins.ROOT
    try:
        binaries = bins.find_or_build(BINARIES, PROGRAM)
    except bins.MissingBinary as e:
        print(f"{PROGRAM}: {e}", file=sys.stderr)
        return 1
    out = opt.out or os.path.join(root, "build-faults" if os.path.isdir(os.path.join(root, "build-faults")) else "build",
                                  "fault-campaign")
    rig = Rig(binaries, out)
    mode_opt = "lockstep" if opt.quick else opt.mode
    try:
        sc = select(scenarios, quick=opt.quick, only=opt.only)
    except ValueError as e:
        print(f"{PROGRAM}: {e}", file=sys.stderr)
        return 2
    modes = ["lockstep", "realtime"] if mode_opt == "both" else [mode_opt]
    if opt.before_after:
        terminate_on_sigterm()
        return before_after(rig, [s for s in sc if "lockstep" in s.modes and s.expect != "attack"], opt.jobs)
    vm_cmd = None
    if opt.vcan and mode_opt != "vcan":
        native = subprocess.run(["ip", "link", "show", "vcan0"], capture_output=True).returncode == 0
        inner = [os.path.join(SCRIPTS, "fault-campaign.sh"), "--mode", "vcan", "--json", "--out", os.path.join(out, "vcan-vm")]
        vm_cmd = inner if native else [os.path.join(SCRIPTS, "vcan-vm.sh"), "--timeout", "900", "--results", out, "--", *inner]
    if not opt.json:
        print(f"{PROGRAM}: Fig. 6 maneuver ({LAW}), {PERIOD:g} s steps, {DURATION:g} s, faults at {T_INJ:g} s cleared at "
              f"{T_CLR:g} s; output in {out}")
        print(HEADER)
    terminate_on_sigterm()
    results = []
    base = {}

    def one(s, mode):
        try:
            return run(rig, s, mode, base.get(mode))
        except KeyboardInterrupt:
            raise
        except Exception as e:   # a campaign bug or a missing binary: the scenario fails, the rest runs
            return error_row(s.name, mode, e)

    def emit(r):
        results.append(r)
        print(json.dumps(r) if opt.json else table_row(r), flush=True)

    try:
        for mode in modes:
            todo = [s for s in sc if mode in s.modes]
            for s in [s for s in todo if s.name in BASELINES]:   # first: the others need its path
                emit(one(s, mode))
                d = os.path.join(out, mode, s.name)
                base[mode] = {float(x["t_s"]): float(x["theta_deg"]) for x in read_csv(os.path.join(d, "plant.csv"))}
            rest = [s for s in todo if s.name not in BASELINES]
            jobs = 1 if mode == "realtime" else opt.jobs
            if jobs == 1:
                for s in rest:
                    emit(one(s, mode))
                continue
            with ThreadPoolExecutor(max_workers=jobs) as ex:
                futures = [ex.submit(one, s, mode) for s in rest]
                try:
                    for f in futures:
                        emit(f.result())
                except KeyboardInterrupt:
                    _STOP.set()
                    ex.shutdown(wait=True, cancel_futures=True)
                    raise
    except KeyboardInterrupt:
        _STOP.set()
        print(f"{PROGRAM}: interrupted; every rig process stopped", file=sys.stderr)
        return 130
    if vm_cmd:
        os.makedirs(out, exist_ok=True)
        vm = subprocess.run(vm_cmd, capture_output=True, text=True)
        got = 0
        for line in vm.stdout.splitlines():
            if line.startswith("{"):
                r = json.loads(line)
                got += 1
                results.append(r)
                print(line if opt.json else vm_table_row(r), flush=True)
        if got == 0:
            results.append({"fault": "vcan-scenarios", "mode": "vcan", "ok": False,
                            "problems": [f"VM run gave no results (exit {vm.returncode}): "
                                         + (vm.stderr.strip().splitlines() or [""])[-1]]})
            print(f"{PROGRAM}: vcan scenarios did not run: exit {vm.returncode}: {vm.stderr.strip()[-300:]}",
                  file=sys.stderr)
    n_short = sum(1 for r in results if not r["ok"])
    if opt.junit:
        junit.write(opt.junit, "fault_campaign", junit_cases(results))
    if not opt.json:
        print(f"{PROGRAM}: {len(results)} scenarios, {len(results) - n_short} ok, {n_short} fell short")
    return 1 if n_short else 0


BEFORE_AFTER = (("before", ("estimator.enabled=0",)), ("after", ()))


def before_after_table(rows):
    """The markdown table of --before-after: rows are (scenario, {variant: result})."""
    def cell(r):
        if r is None or r.get("max_error_deg") is None:
            return "-"
        return f"{r['max_error_deg']:.3f}"
    out = ["| fault | max deviation before (deg) | after (deg) | bound (deg) | after: mode entered, coast (s) | after |",
           "| --- | --- | --- | --- | --- | --- |"]
    for s, by in rows:
        a = by.get("after") or {}
        coast = a.get("coast_s")
        out.append(f"| {s.name} | {cell(by.get('before'))} | {cell(a)} | "
                   f"{'-' if s.bound_deg is None else format(s.bound_deg, 'g')} | "
                   f"{a.get('mode_entered', '-')}, {'-' if coast is None else format(coast, '.0f')} | "
                   f"{verdict(a) if a else '-'} |")
    return out


def before_after(rig, scenarios, jobs):
    """--before-after: each lockstep row with the estimator off and on, each against the
    fault-free run of its own variant. Exit status: 0 when every "after" row is ok."""
    rows = {s.name: {} for s in scenarios}
    try:
        for name, sets in BEFORE_AFTER:
            variant = (name, sets)
            todo = [s for s in scenarios if s.name not in BASELINES]
            base_s = next(s for s in SCENARIOS if s.name == "baseline")
            b = run(rig, base_s, "lockstep", None, variant)
            rows.setdefault("baseline", {})[name] = b
            d = os.path.join(rig.out, f"lockstep-{name}", "baseline")
            base = {float(x["t_s"]): float(x["theta_deg"]) for x in read_csv(os.path.join(d, "plant.csv"))}
            print(f"{PROGRAM}: {name}: baseline {verdict(b)}", file=sys.stderr, flush=True)
            with ThreadPoolExecutor(max_workers=jobs) as ex:
                for s, r in zip(todo, ex.map(lambda s: run(rig, s, "lockstep", base, variant), todo)):
                    rows[s.name][name] = r
                    print(f"{PROGRAM}: {name}: {table_row(r)}", file=sys.stderr, flush=True)
    except KeyboardInterrupt:
        _STOP.set()
        print(f"{PROGRAM}: interrupted; every rig process stopped", file=sys.stderr)
        return 130
    order = [s for s in scenarios if s.name not in BASELINES]
    for line in before_after_table([(s, rows[s.name]) for s in order]):
        print(line)
    return 0 if all((rows[s.name].get("after") or {}).get("ok") for s in order) else 1


if __name__ == "__main__":
    sys.exit(main())
