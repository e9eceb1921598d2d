"""The campaign's scenario table, its selection, its pass/fail rules, its table format and
its reading of the fault scripts' JSON line."""
import dataclasses
import os
import stat

import pytest

from rig import campaign as c


def test_the_scenario_table_is_valid():
    assert c.validate(c.SCENARIOS) == []


def test_the_table_runs_the_documented_scenario_counts():
    lockstep = [s.name for s in c.SCENARIOS if "lockstep" in s.modes]
    realtime = [s.name for s in c.SCENARIOS if "realtime" in s.modes]
    assert len(lockstep) == 29 and lockstep[0] == "baseline"
    assert sorted(realtime) == sorted(["baseline", "sensor-dropout", "drop-sensor-30pct", "delay-sensor-20ms",
                                       "flood-id0", "partition-5s", "freeze-plant-5s", "restart-fw"])


@pytest.mark.parametrize("change, problem", [
    (dict(modes=("lockstep", "sometimes")), "modes"),
    (dict(expect="maybe"), "expect"),
    (dict(detector="oracle"), "detector"),
    (dict(action="explode"), "action"),
    (dict(action="freeze"), "needs who"),
    (dict(rules=("drop id=0x110",)), "more than one way"),
    (dict(inject=()), "injects nothing"),
    (dict(args=("--x",)), "only for actions"),
    (dict(modes=("vcan", "lockstep")), "vcan scenarios"),
])
def test_validate_names_what_is_wrong(change, problem):
    bad = dataclasses.replace(c.Scenario("sensor-stuck", c.LS, inject=("stuck",)), **change)
    problems = c.validate(list(c.SCENARIOS[:1]) + [bad] + [s for s in c.SCENARIOS if s.name in c.QUICK[1:]
                                                          and s.name != "sensor-stuck"])
    assert any(problem in p for p in problems), problems


def test_validate_finds_a_name_listed_twice():
    assert any("listed twice" in p for p in c.validate(list(c.SCENARIOS) + [c.SCENARIOS[1]]))


def test_a_baseline_must_not_inject():
    assert any("baseline injects nothing" in p
               for p in c.validate([c.Scenario("baseline", c.BOTH, expect="none", rules=("drop id=1",))]))


def test_select_quick_and_only():
    assert [s.name for s in c.select(c.SCENARIOS, quick=True)] == list(c.QUICK)
    assert [s.name for s in c.select(c.SCENARIOS, only=["flip-sensor"])] == ["baseline", "flip-sensor"]
    with pytest.raises(ValueError, match="nope"):
        c.select(c.SCENARIOS, only=["nope"])


def result(**kw):
    r = {"detected": True, "recovered": True}
    r.update(kw)
    return r


@pytest.mark.parametrize("expect, res, notes, telemetry, bad, lost, problems", [
    ("detect", result(), [], True, 0, 0, []),
    ("detect", result(detected=False), [], True, 0, 0, ["not detected"]),
    ("detect", result(recovered=False), [], True, 0, 0, ["not recovered"]),
    ("undetectable", result(detected=False), [], True, 0, 0, []),
    ("none", result(detected=False), [], True, 0, 0, []),
    ("none", result(), [], True, 0, 0, ["baseline not clean"]),
    ("detect", result(), ["fault script exit 1"], False, 2, 3,
     ["fault script exit 1", "no telemetry", "2 invalid setpoints", "3 rows lost"]),
])
def test_judge_applies_the_pass_rules(expect, res, notes, telemetry, bad, lost, problems):
    ok, short = c.judge(expect, res, notes, telemetry, bad, lost)
    assert short == problems and ok == (not problems)


def test_table_row_keeps_the_column_format():
    r = {"fault": "sensor-dropout", "mode": "lockstep", "detected": True, "latency_cycles": 3, "latency_s": 30.0,
         "mode_entered": "safe", "max_error_deg": 36.282, "final_error_deg": 0.0003, "recovered": True,
         "rows_lost": 0, "ok": True, "problems": []}
    assert c.table_row(r) == ("sensor-dropout           lockstep yes        3      30 safe           36.282     "
                              "0.000 yes     0  ok")
    r.update(detected=False, latency_cycles=None, latency_s=None, ok=False, problems=["not detected", "x"])
    assert c.table_row(r) == ("sensor-dropout           lockstep no         -       - safe           36.282     "
                              "0.000 yes     0  SHORT: not detected; x")
    assert c.HEADER.split() == ["fault", "mode", "det", "lat_cyc", "lat_s", "mode_entered", "max_err", "final_err",
                                "rec", "lost", "result"]


class FakeRig:
    def __init__(self, sim_t):
        self.sim_t = sim_t
        self.asked = 0

    def gw_stats(self, sock):
        self.asked += 1
        return {"sim_t": str(self.sim_t)}


def fault_script(tmp_path, body):
    p = tmp_path / "fault-x.sh"
    p.write_text("#!/usr/bin/env bash\n" + body)
    p.chmod(p.stat().st_mode | stat.S_IXUSR)
    return [str(p)]


def test_injection_time_comes_from_the_scripts_json_line(tmp_path):
    cmd = fault_script(tmp_path, 'echo "fault-x: holding the fault"\n'
                                 'echo \'{"fault": "x", "sim_time_s": 10040.0}\'\n'
                                 'echo \'{"fault": "x", "sim_time_s": 99.0}\'\n')
    rig = FakeRig(12345.0)
    t, rc = c.run_fault_script(rig, cmd, "sock", dict(os.environ), str(tmp_path / "fault.log"), 10000.0)
    assert (t, rc) == (10040.0, 0) and rig.asked == 0
    assert "holding the fault" in (tmp_path / "fault.log").read_text()


def test_an_unknown_time_in_the_json_line_reads_the_gateway_clock(tmp_path):
    cmd = fault_script(tmp_path, 'echo \'{"fault": "x", "sim_time_s": null}\'; exit 3\n')
    rig = FakeRig(10070.0)
    t, rc = c.run_fault_script(rig, cmd, "sock", dict(os.environ), str(tmp_path / "fault.log"), 10000.0)
    assert (t, rc) == (10070.0, 3) and rig.asked == 1


def test_no_json_line_keeps_the_time_simulation_reached(tmp_path):
    cmd = fault_script(tmp_path, 'echo "first frame sent at sim_t=5.0 s"\n')
    t, _ = c.run_fault_script(FakeRig(1.0), cmd, "sock", dict(os.environ), str(tmp_path / "fault.log"), 10000.0)
    assert t == 10000.0


def test_command_line_errors_are_one_line_and_exit_2(capsys):
    with pytest.raises(SystemExit) as e:
        c.parse_args(["--mode", "sometimes"])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("fault-campaign: ")


def test_fault_frames_are_the_tools_frames_without_its_json_line(tmp_path):
    tool = fault_script(tmp_path, 'echo \'{"fault_kind": "stuck", "frames": 2}\'\necho "210#440FFF0000000000 210#2210"\n')
    rig = c.Rig({"tether-fault": tool[0]}, str(tmp_path))
    assert rig.fault_frames("stuck") == ["210#440FFF0000000000", "210#2210"]
    assert rig.at(10000.0, "stuck") == ["10000 ab 210#440FFF0000000000", "10000 ab 210#2210"]
