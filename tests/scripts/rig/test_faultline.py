"""The fault scripts' JSON line: printed by scripts/lib/fault-common.sh, read by rig.faultline."""
import json
import os
import subprocess

import pytest

from conftest import REPO
from rig import faultline

COMMON = os.path.join(REPO, "scripts", "lib", "fault-common.sh")


def test_parse_takes_a_fault_record():
    rec = faultline.parse('{"fault": "partition", "kind": null, "target": "both", "sim_time_s": 10000.0, '
                          '"time_source": "gateway", "undo": "x"}\n')
    assert rec["fault"] == "partition"
    assert faultline.injection_time(rec) == 10000.0


@pytest.mark.parametrize("line", [
    "fault-partition: link cut (both)",
    "tether-canutil spoof: first frame sent at sim_t=15380.000 s",
    '{"injector": "spoof", "first_frame_sim_time_s": 15380.0}',   # the injector's own line
    "{not json",
    "[1, 2]",
    '{"fault": 3}',
    '{"fault": "stuck", "value": 1}',   # no sim_time_s: a tool's line, not a script's
    "",
])
def test_parse_ignores_lines_that_are_not_fault_records(line):
    assert faultline.parse(line) is None


@pytest.mark.parametrize("value, expected", [(12.5, 12.5), (0, 0.0), (None, None), (True, None), ("10", None)])
def test_injection_time_is_a_number_or_none(value, expected):
    assert faultline.injection_time({"fault": "x", "sim_time_s": value}) == expected
    assert faultline.injection_time(None) is None


def bash(script, stdin=""):
    """Runs script after sourcing fault-common.sh (its traps off); (stdout, stderr)."""
    r = subprocess.run(["bash", "-c", f'source "{COMMON}"; trap - EXIT INT TERM; {script}'],
                       input=stdin, capture_output=True, text=True, timeout=30,
                       env=dict(os.environ, FAULT_NAME="fault-test"))
    assert r.returncode == 0, r.stderr
    return r.stdout, r.stderr


def records(stdout):
    return [r for r in (faultline.parse(l) for l in stdout.splitlines()) if r is not None]


def test_fault_report_prints_one_record_with_every_key():
    out, _ = bash("""FAULT_UNDO=("ip link set vcan0 up" 'echo "a\\b"'); fault_report busdown "" vcan0 10020.5 gateway
                     fault_report busdown "" vcan0 1 gateway""")
    recs = records(out)
    assert len(recs) == 1
    assert recs[0] == {"fault": "busdown", "kind": None, "target": "vcan0", "sim_time_s": 10020.5,
                       "time_source": "gateway", "undo": 'ip link set vcan0 up; echo "a\\b"'}


def test_fault_report_without_gateway_says_the_time_is_unknown():
    out, _ = bash("fault_report sensor stuck unix:plant")
    (rec,) = records(out)
    assert rec["kind"] == "stuck" and rec["sim_time_s"] is None and rec["time_source"] is None
    assert rec["undo"] is None


def test_relay_takes_the_injectors_first_frame_time_and_passes_text_through():
    text = ("tether-canutil spoof: first frame sent at sim_t=1234.567 s\n"
            "tether-canutil spoof: unix:sp: 2 forged frame(s) of 0x110; first frame at sim_t=1234.567 s\n")
    out, _ = bash("fault_relay_injector spoof 110", stdin=text)
    lines = out.splitlines()
    assert lines[0] == text.splitlines()[0] and lines[2] == text.splitlines()[1]
    (rec,) = records(out)
    assert rec["fault"] == "spoof" and rec["sim_time_s"] == 1234.567 and rec["time_source"] == "first_frame"


def test_relay_of_an_unknown_time_reports_null():
    out, _ = bash("fault_relay_injector flood 000",
                  stdin="tether-canutil flood: first frame sent at sim_t=unknown\n")
    (rec,) = records(out)
    assert rec["sim_time_s"] is None


def test_relay_reads_the_injectors_json_line_and_keeps_stdout_to_one_record():
    line = json.dumps({"injector": "replay", "first_frame_sim_time_s": 15380.0})
    out, err = bash("fault_relay_injector replay unix:ctl", stdin=line + "\n")
    (rec,) = records(out)
    assert rec["sim_time_s"] == 15380.0
    assert line in err and line not in out


def test_relay_without_any_time_line_still_reports_once_at_the_end():
    out, _ = bash("fault_relay_injector replay unix:ctl", stdin="something else\n")
    assert out.splitlines()[0] == "something else"
    (rec,) = records(out)
    assert rec["sim_time_s"] is None


def test_a_tools_own_json_lines_go_to_stderr():
    out, err = bash("fault_tool_json_to_stderr", stdin='tether-fault: sent\n{"tool": "tether-fault"}\n')
    assert out == "tether-fault: sent\n" and err == '{"tool": "tether-fault"}\n'
