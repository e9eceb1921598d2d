#!/usr/bin/env python3
"""A lockstep run whose period is not a whole millisecond (SimStep carries dt in 1 ms steps) ends or
is refused, never hangs: tether-fw and tether-plant with --set controller.period_s=1.0005 --set
sensor.period_s=1.0005 for 4000 s on the unix bus, each under a timeout. Both refuse at start with
one error line (exit 2); a whole-millisecond period (1.001 s) still runs to the duration.

usage: lockstep_period_test.py TETHER_FW TETHER_PLANT
"""
import json
import os
import subprocess
import sys
import tempfile

TIMEOUT_S = 60


def run_pair(fw, plant, period, workdir, tag):
    bus = f"unix:lockstep-period-{os.getpid()}-{tag}"
    sets = ["--set", f"controller.period_s={period}", "--set", f"sensor.period_s={period}"]
    js = os.path.join(workdir, f"fw-{tag}.json")
    p = subprocess.Popen([plant, "--bus", bus, "--lockstep", "--duration-s", "4000", "--log-level", "warn"] + sets,
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    f = subprocess.Popen([fw, "--bus", bus, "--lockstep", "--mode", "maneuver", "--duration-s", "4000",
                          "--json-summary", js, "--log-level", "warn"] + sets,
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    out = {}
    for name, proc in (("fw", f), ("plant", p)):
        try:
            _, err = proc.communicate(timeout=TIMEOUT_S)
            out[name] = (proc.returncode, err)
        except subprocess.TimeoutExpired:
            proc.kill()
            _, err = proc.communicate()
            out[name] = (None, err)  # hung
    return out, js


def main():
    fw, plant = sys.argv[1], sys.argv[2]
    failures = []

    def check(what, ok, detail=""):
        print(("ok: " if ok else "FAIL: ") + what + ("" if ok else f" ({detail})"))
        if not ok:
            failures.append(what)

    with tempfile.TemporaryDirectory() as d:
        out, _ = run_pair(fw, plant, 1.0005, d, "bad")
        for name in ("fw", "plant"):
            rc, err = out[name]
            lines = err.splitlines()
            check(f"{name}: period 1.0005 s does not hang", rc is not None, err[-300:])
            check(f"{name}: refused with exit 2 and one line naming milliseconds",
                  rc == 2 and len(lines) == 1 and lines[0].startswith(f"tether-{name}: error: ")
                  and "milliseconds" in lines[0], (rc, err[-300:]))
        out, js = run_pair(fw, plant, 1.001, d, "good")
        check("period 1.001 s: the controller runs to the duration", out["fw"][0] == 0, out["fw"])
        if out["fw"][0] == 0:
            with open(js) as fh:
                j = json.load(fh)
            check("period 1.001 s: reason duration", j["reason"] == "duration", j["reason"])
        check("period 1.001 s: the plant ends", out["plant"][0] is not None, out["plant"])
    if failures:
        print(f"{len(failures)} check(s) failed", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
