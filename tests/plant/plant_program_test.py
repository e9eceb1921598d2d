#!/usr/bin/python3
"""tether-plant as a program (real binary, in-process mem: bus, no controller):
  * the JSON summary has exactly the documented keys, in order, and null for values it has not
    got (no target, no setpoint);
  * the CSV's ctl_mode column is "none" before any controller status;
  * write errors of the CSV are counted after the writer has stopped (read after close) and make
    the run fail with one "tether-plant: error:" line;
  * usage errors are one line naming the program, exit 2.
Usage: plant_program_test.py PATH_TO_TETHER_PLANT
"""
import csv
import json
import os
import subprocess
import sys
import tempfile

KEYS = ["node", "stop_reason", "bus", "lockstep", "time_scale", "sim_time_s", "wall_s", "samples",
        "samples_published", "samples_skipped", "frames_caught_up", "steps", "steps_republished", "steps_ignored", "final_theta_deg",
        "final_rate_rad_s", "target_deg", "final_error_deg", "settle_time_s", "min_res_u_ohm", "max_res_u_ohm",
        "cycle_slips", "controller_mode", "controller_restarts_seen", "setpoints", "setpoints_rejected",
        "setpoints_clamped", "setpoint_loss_events", "faults_applied", "faults_cleared", "faults_rejected", "faults_scheduled",
        "frames_rejected", "rejected", "tx_frames", "rx_frames", "tx_errors", "rx_errors", "csv_write_errors",
        "bus_log_write_errors", "physics", "model_mismatch", "min_tether_temp_K", "max_tether_temp_K",
        "min_res_i_ohm", "max_res_i_ohm", "max_bank_temp_K", "max_bank_power_W", "bank_derated_samples",
        "bursts_caught_up"]

failures = []


def check(what, ok, detail=""):
    print(("ok: " if ok else "FAIL: ") + what + ("" if ok else f" ({detail})"))
    if not ok:
        failures.append(what)


def main():
    plant = sys.argv[1]
    with tempfile.TemporaryDirectory(prefix="tether-plant-prog-") as d:
        js, cs, log = (os.path.join(d, n) for n in ("p.json", "p.csv", "bus.log"))
        r = subprocess.run([plant, "--bus", "mem:prog", "--time-scale", "1000", "--duration-s", "20", "--csv", cs,
                            "--bus-log", log, "--json-summary", js, "--log-level", "warn"],
                           capture_output=True, text=True, timeout=60)
        check("a 20 s run exits 0", r.returncode == 0, r.stderr)
        check("the stdout summary line", r.stdout.startswith("tether-plant: summary: stop=duration reached t=20.0 s "
                                                             "samples=21 "), r.stdout)
        with open(js) as f:
            text = f.read()
        j = json.loads(text)
        check("JSON summary is one line", text.count("\n") == 1, repr(text[:60]))
        check("JSON summary keys, in order", list(j) == KEYS, list(j))
        check("JSON values", j["node"] == "plant" and j["stop_reason"] == "duration reached" and j["bus"] == "mem:prog"
              and j["lockstep"] is False and j["sim_time_s"] == 20.0 and j["samples"] == 21, j)
        check("no controller: mode none, no target, no settle time, no resistance range",
              j["controller_mode"] == "none" and j["target_deg"] is None and j["settle_time_s"] is None
              and j["final_error_deg"] is None and j["min_res_u_ohm"] is None and j["rejected"] == {}, j)
        check("no write errors", j["csv_write_errors"] == 0 and j["tx_errors"] == 0 and j["rx_errors"] == 0, j)
        with open(cs, newline="") as f:
            rows = list(csv.DictReader(f))
        check("one CSV row per sample", len(rows) == 21, len(rows))
        check("ctl_mode is none before a controller status", all(row["ctl_mode"] == "none" for row in rows),
              rows[0] if rows else None)
        res_i = 27.4e-9 * 5000.0 / (3.141592653589793 * 1e-6)
        check("thermal effects off: CSV Res_i is the fixed 43.6085 Ohm, temperatures the initial 293.15 K",
              all(abs(float(row["res_i_ohm"]) - res_i) < 1e-5 and row["tether_K"] == "293.1500"
                  and row["bank_K"] == "293.1500" and row["bank_derated"] == "0" for row in rows),
              rows[0] if rows else None)
        check("thermal effects off: JSON Res_i range is the fixed value",
              abs(j["min_res_i_ohm"] - res_i) < 1e-9 and j["max_res_i_ohm"] == j["min_res_i_ohm"], j)
        r = subprocess.run([plant, "--bus", "mem:prog2", "--time-scale", "1000", "--duration-s", "600",
                            "--json-summary", js, "--log-level", "warn", "--set", "tether.thermal=1",
                            "--set", "actuator.bank_thermal=1"], capture_output=True, text=True, timeout=60)
        with open(js) as f:
            jt = json.load(f)
        check("thermal effects on: exit 0, physics names them, the tether warms in the sun",
              r.returncode == 0 and jt["physics"] == ["tether_temperature", "bank_heat"]
              and jt["max_tether_temp_K"] > 293.2 and jt["max_res_i_ohm"] > res_i, (r.stderr, jt))
        with open(log) as f:
            lines = f.read().splitlines()
        check("bus log: candump -l lines of the frames sent", len(lines) == j["tx_frames"]
              and all(l.startswith("(") and " memprog " in l for l in lines), lines[:2])

        if os.path.exists("/dev/full"):
            r = subprocess.run([plant, "--bus", "mem:full", "--time-scale", "1000", "--duration-s", "5", "--csv",
                                "/dev/full", "--json-summary", js, "--log-level", "warn"],
                               capture_output=True, text=True, timeout=60)
            with open(js) as f:
                j = json.load(f)
            err = [l for l in r.stderr.splitlines() if l.startswith("tether-plant: error:")]
            check("a CSV on a full disk: exit 1", r.returncode == 1, r.returncode)
            check("a CSV on a full disk: one error line", err == ["tether-plant: error: write errors in the CSV or "
                                                                  "bus log"], r.stderr)
            check("a CSV on a full disk: the summary counts the errors of the closed writer",
                  j["csv_write_errors"] > 0, j["csv_write_errors"])
            r = subprocess.run([plant, "--bus", "mem:full", "--time-scale", "1000", "--duration-s", "5",
                                "--bus-log", "/dev/full", "--json-summary", js, "--log-level", "warn"],
                               capture_output=True, text=True, timeout=60)
            with open(js) as f:
                j = json.load(f)
            err = [l for l in r.stderr.splitlines() if l.startswith("tether-plant: error:")]
            check("a bus log on a full disk: exit 1 and one error line",
                  r.returncode == 1 and len(err) == 1, (r.returncode, r.stderr))
            check("a bus log on a full disk: the summary counts its errors",
                  j["bus_log_write_errors"] > 0 and j["csv_write_errors"] == 0, j)

        # Lockstep steps in whole milliseconds (SimStep's dt): another period is refused at once,
        # never a run that hangs.
        r = subprocess.run([plant, "--bus", "mem:ms", "--lockstep", "--duration-s", "4000", "--set",
                            "controller.period_s=1.0005", "--set", "sensor.period_s=1.0005"],
                           capture_output=True, text=True, timeout=30)
        lines = r.stderr.splitlines()
        check("lockstep with a period of 1.0005 s: exit 2, one line naming milliseconds",
              r.returncode == 2 and len(lines) == 1 and lines[0].startswith("tether-plant: error: ")
              and "milliseconds" in lines[0], (r.returncode, r.stderr))

        for args in (["--time-scale", "nan"], ["--no-such-option"], ["--set", "tether.length_m=-5"],
                     ["--cpu", "-1"], ["--cpu", "4096"], ["--cpu", "x"], ["--rt-priority", "0"],
                     ["--rt-priority", "100"]):
            r = subprocess.run([plant, "--bus", "mem:bad"] + args, capture_output=True, text=True, timeout=30)
            lines = r.stderr.splitlines()
            check(f"usage error {args}: exit 2, one line", r.returncode == 2 and len(lines) == 1
                  and lines[0].startswith("tether-plant: error: "), r.stderr)
        # --cpu N and --rt run the loop thread pinned (and SCHED_FIFO where permitted: else one
        # warning line, never a failure); the results are those of an unpinned run.
        cpu = sorted(os.sched_getaffinity(0))[-1]
        outs = []
        for extra in ([], ["--cpu", str(cpu), "--rt"]):
            r = subprocess.run([plant, "--bus", "mem:pin", "--time-scale", "1000", "--duration-s", "3",
                                "--json-summary", js, "--log-level", "warn"] + extra,
                               capture_output=True, text=True, timeout=60)
            with open(js) as f:
                j = json.load(f)
            outs.append(j)
            check(f"run with {extra or 'no pinning'}: exit 0", r.returncode == 0, (r.returncode, r.stderr))
        check("--cpu --rt: the same samples as an unpinned run", outs[0]["samples"] == outs[1]["samples"],
              (outs[0]["samples"], outs[1]["samples"]))
    if failures:
        print(f"{len(failures)} check(s) failed", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
