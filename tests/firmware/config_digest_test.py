#!/usr/bin/env python3
"""Controller and plant refuse to run with different shared values (common/config_digest.hpp):
tether-plant and tether-fw in lockstep on the unix bus, the plant with --set
actuator.res_u_max_ohm=5000 and the controller without: tether-fw exits 2 with one error line
naming actuator.res_u_max_ohm, and the plant received no setpoint. With equal configurations
(both with the --set) the run proceeds to its duration.

usage: config_digest_test.py TETHER_FW TETHER_PLANT
"""
import json
import os
import signal
import subprocess
import sys
import tempfile
import time

TIMEOUT_S = 60


def run_pair(fw, plant, plant_sets, fw_sets, workdir, tag):
    bus = f"unix:config-digest-{os.getpid()}-{tag}"
    pjs = os.path.join(workdir, f"plant-{tag}.json")
    fjs = os.path.join(workdir, f"fw-{tag}.json")
    p = subprocess.Popen([plant, "--bus", bus, "--lockstep", "--duration-s", "60", "--log-level", "warn",
                          "--json-summary", pjs] + plant_sets,
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    time.sleep(0.3)  # the plant's first digest goes out before the controller listens
    f = subprocess.Popen([fw, "--bus", bus, "--lockstep", "--mode", "maneuver", "--duration-s", "60",
                          "--json-summary", fjs, "--log-level", "warn"] + fw_sets,
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    out = {}
    try:
        _, err = f.communicate(timeout=TIMEOUT_S)
        out["fw"] = (f.returncode, err)
    except subprocess.TimeoutExpired:
        f.kill()
        _, err = f.communicate()
        out["fw"] = (None, err)
    try:
        _, err = p.communicate(timeout=5)
    except subprocess.TimeoutExpired:  # a lockstep plant waits for steps: stop it
        p.send_signal(signal.SIGINT)
        try:
            _, err = p.communicate(timeout=TIMEOUT_S)
        except subprocess.TimeoutExpired:
            p.kill()
            _, err = p.communicate()
    out["plant"] = (p.returncode, err)
    summaries = {}
    for name, path in (("fw", fjs), ("plant", pjs)):
        try:
            with open(path) as fh:
                summaries[name] = json.load(fh)
        except (OSError, ValueError):
            summaries[name] = None
    return out, summaries


def main():
    fw, plant = sys.argv[1], sys.argv[2]
    failures = []

    def check(what, ok, detail=""):
        print(("ok: " if ok else "FAIL: ") + what + ("" if ok else f" ({detail})"))
        if not ok:
            failures.append(what)

    res = ["--set", "actuator.res_u_max_ohm=5000"]
    with tempfile.TemporaryDirectory() as d:
        out, js = run_pair(fw, plant, res, [], d, "differ")
        rc, err = out["fw"]
        errors = [l for l in err.splitlines() if l.startswith("tether-fw: error: ")]
        check("differing res_u_max_ohm: tether-fw exits 2", rc == 2, (rc, err[-400:]))
        check("differing res_u_max_ohm: one error line naming the value",
              len(errors) == 1 and "configuration differs from the plant's: actuator.res_u_max_ohm" in errors[0]
              and "controller.period_s" not in errors[0], err[-400:])
        check("differing res_u_max_ohm: the controller's summary says why",
              js["fw"] is not None and js["fw"].get("reason") == "config", js["fw"])
        check("differing res_u_max_ohm: the plant received no setpoint and no step",
              js["plant"] is not None and js["plant"].get("setpoints") == 0 and js["plant"].get("steps") == 0,
              js["plant"])

        out, js = run_pair(fw, plant, res, res, d, "equal")
        check("equal configurations: the controller runs to the duration", out["fw"][0] == 0, out["fw"])
        check("equal configurations: reason duration",
              js["fw"] is not None and js["fw"].get("reason") == "duration", js["fw"])
        check("equal configurations: no configuration error", "configuration differs" not in out["fw"][1])
    if failures:
        print(f"{len(failures)} check(s) failed", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
