#!/usr/bin/python3
"""The gateway programs' machine-readable output (real binaries, AF_UNIX bus):
  * tether-fault prints one JSON line of what it injected (kind, wire kind, value, unit, clear,
    bus, simulation time); --print stays the two frames only;
  * tether-canutil spoof/replay/flood print one JSON line of the injection next to their text
    lines (which the fault scripts parse and which therefore stay as they are);
  * tether-gw --json-summary writes its counters under the same keys, in the same order.
Usage: programs_test.py --fault PATH --canutil PATH --gw PATH
"""
import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time

T1234 = "112#00330070682D0100"  # SensorTime, sim_time_s 1234.567 (valid CRC, codec-encoded)
ANGLE = "110#6E050500404B4C00"  # SensorAngle, an E2E frame to spoof

failures = []


def check(what, ok, detail=""):
    print(("ok: " if ok else "FAIL: ") + what + ("" if ok else f" ({detail})"))
    if not ok:
        failures.append(what)


def json_lines(text):
    out = []
    for line in text.splitlines():
        if line.startswith("{"):
            out.append(json.loads(line))
    return out


def wait_member(bus_dir, name):
    for _ in range(500):
        d = os.path.join(bus_dir, name)
        if os.path.isdir(d) and any(f.endswith(".sock") for f in os.listdir(d)):
            return True
        time.sleep(0.02)
    return False


class Sender:
    """tether-canutil send: FRAMES repeated at 1 kHz until stopped."""

    def __init__(self, canutil, bus, *frames):
        self.p = subprocess.Popen([canutil, "send", bus, *frames, "--count", "100000", "--gap-ms", "1"],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    def stop(self):
        self.p.send_signal(signal.SIGINT)
        self.p.wait(timeout=10)


def run(cmd, **kw):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=30, **kw)


def test_fault(a):
    r = run([a.fault, "--bus", "unix:tf", "bias", "--value-deg", "2"])
    check("tether-fault bias exits 0", r.returncode == 0, r.stderr)
    lines = r.stdout.splitlines()
    check("tether-fault keeps its text line", len(lines) == 2 and lines[0].startswith("tether-fault: sensor bias step")
          and "undo: tether-fault --bus unix:tf bias --clear" in lines[0], r.stdout)
    js = json_lines(r.stdout)
    check("tether-fault prints one JSON line", len(js) == 1, r.stdout)
    if js:
        j = js[0]
        check("tether-fault JSON keys", list(j) == ["injector", "kind", "wire_kind", "value", "unit", "clear", "bus",
                                                    "sim_time_s"], list(j))
        check("tether-fault JSON says what was injected",
              j["injector"] == "tether-fault" and j["kind"] == "bias" and j["wire_kind"] == 3 and j["unit"] == "rad"
              and abs(j["value"] - 0.03490658503988659) < 1e-12 and j["clear"] is False and j["bus"] == "unix:tf", j)
        check("tether-fault without a SensorTime: sim_time_s null", j["sim_time_s"] is None, j)

    r = run([a.fault, "--bus", "unix:tf", "res-open", "--clear"])
    js = json_lines(r.stdout)
    check("tether-fault --clear JSON", r.returncode == 0 and len(js) == 1 and js[0]["clear"] is True
          and js[0]["kind"] == "res-open" and js[0]["wire_kind"] == 9 and js[0]["value"] is None
          and js[0]["unit"] == "", r.stdout)

    r = run([a.fault, "--print", "res-stuck", "--value", "500", "--counter", "3"])
    check("tether-fault --print prints only the two frames",
          r.returncode == 0 and r.stdout == "210#FF03FF0000000000 210#7214080000FA4300\n", repr(r.stdout))

    s = Sender(a.canutil, "unix:ts", T1234)
    try:
        wait_member(os.environ["TETHER_BUS_DIR"], "ts")
        r = run([a.fault, "--bus", "unix:ts", "dropout", "--sim-sync-s", "5"])
    finally:
        s.stop()
    js = json_lines(r.stdout)
    check("tether-fault --sim-sync-s: the simulation time of the injection",
          r.returncode == 0 and len(js) == 1 and js[0]["sim_time_s"] == 1234.567 and js[0]["value"] is None, r.stdout)


def test_canutil(a, d):
    s = Sender(a.canutil, "unix:fl", T1234)
    try:
        wait_member(os.environ["TETHER_BUS_DIR"], "fl")
        r = run([a.canutil, "flood", "unix:fl", "--id", "0", "--rate-hz", "100", "--duration-s", "0.2",
                 "--sim-sync-s", "5"])
    finally:
        s.stop()
    lines = r.stdout.splitlines()
    check("flood exits 0", r.returncode == 0, r.stderr)
    check("flood keeps its first-frame line", "tether-canutil flood: first frame sent at sim_t=1234.567 s" in lines,
          r.stdout)
    js = json_lines(r.stdout)
    check("flood prints one JSON line", len(js) == 1, r.stdout)
    if js:
        j = js[0]
        check("flood JSON", j["injector"] == "canutil-flood" and j["fault"] == "flood" and j["bus"] == "unix:fl"
              and j["id"] == "0x0" and j["first_frame_sim_time_s"] == 1234.567 and j["sent"] is True
              and j["rate_hz"] == 100 and j["len"] == 8, j)
        check("flood JSON line right after the first-frame line",
              lines.index("tether-canutil flood: first frame sent at sim_t=1234.567 s") + 1
              == next(i for i, l in enumerate(lines) if l.startswith("{")), r.stdout)

    s = Sender(a.canutil, "unix:sp", T1234, ANGLE)
    try:
        wait_member(os.environ["TETHER_BUS_DIR"], "sp")
        r = run([a.canutil, "spoof", "unix:sp", "--id", "110", "--counter-delta", "1", "--data-id", "E111",
                 "--count", "2", "--sim-sync-s", "5"])
    finally:
        s.stop()
    js = json_lines(r.stdout)
    check("spoof exits 0", r.returncode == 0, r.stderr)
    check("spoof JSON", len(js) == 1 and js[0]["injector"] == "canutil-spoof" and js[0]["fault"] == "spoof-data-id"
          and js[0]["id"] == "0x110" and js[0]["data_id"] == "0xE111" and js[0]["own_data_id"] is False
          and js[0]["counter_delta"] == 1 and js[0]["count"] == 2 and js[0]["first_frame_sim_time_s"] == 1234.567,
          r.stdout)

    s = Sender(a.canutil, "unix:sf", T1234)
    dump = subprocess.Popen([a.canutil, "dump", "unix:sf", "--id", "112", "--duration-s", "8"],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        wait_member(os.environ["TETHER_BUS_DIR"], "sf")
        time.sleep(0.3)   # the dump has joined too
        r = run([a.canutil, "spoof", "unix:sf", "--id", "112", "--follow", "--counter-delta", "1", "--sim-time-s",
                 "60000000", "--burst", "2", "--count", "1", "--sim-sync-s", "5"])
    finally:
        s.stop()
        dump.send_signal(signal.SIGINT)
        dumped = dump.communicate(timeout=10)[0]
    js = json_lines(r.stdout)
    check("spoof --follow --sim-time-s --burst exits 0", r.returncode == 0, r.stderr)
    check("spoof payload JSON", len(js) == 1 and js[0]["payload"] == "sim_time" and js[0]["value"] == 6e7
          and js[0]["follow"] is True and js[0]["burst"] == 2 and js[0]["trigger"] is None, r.stdout)
    forged = {l.split()[-1] for l in dumped.splitlines() if "112#" in l} - {T1234}
    check("spoof --burst 2 sends two forgeries, different from the genuine frame", len(forged) == 2, dumped[-400:])
    for bad in (["--id", "110", "--setpoint-ohm", "0"], ["--id", "100", "--sim-time-s", "5"],
                ["--id", "100", "--setpoint-ohm", "0", "--open-circuit"], ["--id", "112", "--burst", "13"]):
        r = run([a.canutil, "spoof", "unix:none", *bad, "--timeout-s", "0.1"])
        check(f"spoof {' '.join(bad)}: exit 2, one error line", r.returncode == 2 and len(r.stderr.splitlines()) == 1
              and r.stderr.startswith("tether-canutil: error: "), r.stderr)

    r = run([a.canutil, "spoof", "unix:none", "--id", "110", "--timeout-s", "0.1"])
    js = json_lines(r.stdout)
    check("spoof without traffic: exit 1, one error line", r.returncode == 1 and len(r.stderr.splitlines()) == 1
          and r.stderr.startswith("tether-canutil: error: spoof: "), r.stderr)
    check("spoof without traffic: JSON line with sent false",
          len(js) == 1 and js[0]["sent"] is False and js[0]["first_frame_sim_time_s"] is None
          and js[0]["fault"] == "spoof-counter", r.stdout)

    log = os.path.join(d, "old.log")
    with open(log, "w") as f:
        f.write("(1.000000) unixrp 110#6E050500404B4C00\n(1.001000) unixrp 112#00330070682D0100\n")
    r = run([a.canutil, "replay", "unix:rp", log])
    js = json_lines(r.stdout)
    check("replay JSON", r.returncode == 0 and len(js) == 1 and js[0]["injector"] == "canutil-replay"
          and js[0]["fault"] == "replay" and js[0]["id"] is None and js[0]["file"] == log and js[0]["loops"] == 1
          and js[0]["timed"] is False and js[0]["first_frame_sim_time_s"] is None, r.stdout)


def test_gw(a, d):
    out = os.path.join(d, "gw.json")
    p = subprocess.Popen([a.gw, "--a", "unix:ga", "--b", "unix:gb", "--json-summary", out],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_member(os.environ["TETHER_BUS_DIR"], "ga")
    wait_member(os.environ["TETHER_BUS_DIR"], "gb")
    run([a.canutil, "send", "unix:ga", T1234, ANGLE])
    time.sleep(0.2)
    p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=10)
    check("tether-gw exits 0", p.returncode == 0, stderr)
    check("tether-gw prints its counters summary", "tether-gw: stopped; rx_ab=" in stdout, stdout)
    try:
        with open(out) as f:
            text = f.read()
        j = json.loads(text)
    except (OSError, ValueError) as e:
        check("tether-gw --json-summary is one JSON object", False, str(e))
        return
    check("tether-gw JSON is one line", text.count("\n") == 1 and text.endswith("\n"), repr(text[:80]))
    check("tether-gw JSON keys, in order",
          list(j) == ["rx_ab", "rx_ba", "fwd_ab", "fwd_ba", "dropped_rule", "dropped_cut", "duplicated", "delayed",
                      "reordered", "flipped", "queue_overflow", "send_failed_ab", "send_failed_ba"], list(j))
    check("tether-gw counted the frames", j["rx_ab"] == 2 and j["fwd_ab"] == 2 and j["rx_ba"] == 0, j)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--fault", required=True)
    ap.add_argument("--canutil", required=True)
    ap.add_argument("--gw", required=True)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="tether-gw-programs-") as d:
        os.environ["TETHER_BUS_DIR"] = os.path.join(d, "bus")
        test_fault(a)
        test_canutil(a, d)
        test_gw(a, d)
    if failures:
        print(f"{len(failures)} check(s) failed", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
