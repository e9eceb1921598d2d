"""The campaign's scenario table, its selection, its pass/fail rules, its table format and
its reading of the fault scripts' JSON line."""
import dataclasses
import os
import stat

import pytest

from rig import campaign as c


ATTACKS = ("takeover-setpoint", "replay-command", "forged-faultinject", "forged-sensortime", "forged-digest")


def test_the_scenario_table_is_valid():
    assert c.validate(c.SCENARIOS) == []


def test_the_table_runs_the_documented_scenario_counts():
    lockstep = [s.name for s in c.SCENARIOS if "lockstep" in s.modes]
    realtime = [s.name for s in c.SCENARIOS if "realtime" in s.modes]
    assert len(lockstep) == 32 + 1 + 2 * len(ATTACKS) and lockstep[0] == "baseline"
    for new in ("sensor-stuck-plausible", "sensor-drift", "sensor-bias-2deg-start"):
        assert new in lockstep and new not in realtime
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
    (dict(rides="somehow"), "rides"),
    (dict(bound_deg=-1.0), "positive number"),
    (dict(bound_rt_deg=2.0), "real time bound"),
    (dict(inject=(), sets=("sensor.theta_bias_rad",)), "SECTION.KEY=VALUE"),
    (dict(sets=("sensor.theta_bias_rad=0.1",)), "more than one way"),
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


@pytest.mark.parametrize("rides, res, problems", [
    ("coast", dict(coast_s=300.0, safe_after_fault=False, bound_deg=1.0, max_error_deg=0.2), []),
    ("coast", dict(coast_s=0.0, safe_after_fault=False, bound_deg=1.0, max_error_deg=0.2),
     ["never coasted (expected: isolated, coasting)"]),
    ("coast", dict(coast_s=300.0, safe_after_fault=True, bound_deg=None, max_error_deg=30.0),
     ["entered SAFE (expected: ridden through on the estimate)"]),
    ("estimate", dict(coast_s=0.0, safe_after_fault=False, bound_deg=1.0, max_error_deg=1.5),
     ["max error 1.5 deg above the bound 1 deg"]),
    ("estimate", dict(coast_s=None, safe_after_fault=True, bound_deg=None, max_error_deg=1.5),
     ["no estimator in tether-fw's summary (estimator.enabled=0?)"]),
    ("", dict(coast_s=None, safe_after_fault=True, bound_deg=2.0, max_error_deg=None),
     ["max error None deg above the bound 2 deg"]),
    ("", dict(coast_s=None, safe_after_fault=True, bound_deg=None, max_error_deg=50.0), []),
])
def test_judge_ride_checks_the_estimators_outcome_and_the_bound(rides, res, problems):
    assert c.judge_ride(rides, res) == problems


def test_every_sensor_row_has_the_estimators_outcome_and_a_bound():
    for s in c.SCENARIOS:
        if s.name.startswith("sensor-"):
            assert s.rides in ("coast", "estimate") and s.bound_deg is not None, s.name


def test_before_after_table_puts_both_deviations_side_by_side():
    s = c.Scenario("sensor-dropout", c.LS, inject=("dropout",), rides="coast", bound_deg=1.0)
    after = {"max_error_deg": 0.212, "mode_entered": "maneuver", "coast_s": 3010.0, "ok": True, "problems": []}
    lines = c.before_after_table([(s, {"before": {"max_error_deg": 36.1}, "after": after})])
    assert lines[0].startswith("| fault | max deviation before (deg) | after (deg) | bound (deg)")
    assert lines[2] == "| sensor-dropout | 36.100 | 0.212 | 1 | maneuver, 3010 | ok |"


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


# ---- attack rows ------------------------------------------------------------------------------
def rows(name):
    return {s.name: s for s in c.SCENARIOS}[name]


@pytest.mark.parametrize("name", ATTACKS)
def test_every_attack_runs_in_lockstep_with_keys_off_and_on(name):
    off, on = rows(name), rows(name + "-keys")
    assert off.expect == on.expect == "attack" and off.modes == on.modes == c.LS
    assert not off.keys and on.keys
    assert (off.action, off.args) == (on.action, on.args)   # the same attack, only the keys differ
    assert off.detector == on.detector == "flags"
    assert off.outcome and on.outcome and not off.rejects
    assert off.pace_ms == on.pace_ms == c.PACE_MS > 0


@pytest.mark.parametrize("name", ATTACKS)
def test_with_keys_every_attack_has_no_effect_and_is_counted(name):
    on = rows(name + "-keys")
    assert on.effect is False and on.recovers is True and on.detected is False and on.rejects
    # keys off: the attack does what it is for, except the forged SensorTime frames, which the
    # estimator (the default) coasts through as missing samples
    assert rows(name).effect is (name != "forged-sensortime")


def test_the_sensor_time_forgery_is_rejected_by_the_controller_with_keys():
    off, on = rows("forged-sensortime"), rows("forged-sensortime-keys")
    assert ("fw", "missing_auth") in on.rejects   # the SensorTime frames are verified by tether-fw
    # keys off: a time fault, coasted through (no SAFE with the estimator); the forged clock
    # neither ends nor jumps the run
    assert (off.detected, off.effect, off.recovers) == (True, False, True)


def test_the_forged_digest_stops_tether_fw_without_keys_and_does_nothing_with_them():
    off, on = rows("forged-digest"), rows("forged-digest-keys")
    assert off.fw_exit == 2 and on.fw_exit == 0   # keys off: the mismatch stop is the attack's effect
    assert ("fw", "missing_auth") in on.rejects


def test_forged_digest_frames_are_crc_valid_config_digests_for_every_counter():
    assert c._crc8_j1850(b"123456789") == 0x4B   # CRC-8 SAE J1850 check value
    frames = c.forged_digest_frames(1, 0xBAD)
    assert len(frames) == 16
    for counter, text in enumerate(frames):
        ident, hexdata = text.split("#")
        data = bytes.fromhex(hexdata)
        assert int(ident, 16) == 0x500 and len(data) == 8
        assert data[0] == c._crc8_j1850(bytes([0x00, 0xE5]) + data[1:])
        v = int.from_bytes(data, "little")
        assert (v >> 8) & 0xF == counter
        assert (v >> 12) & 0xFF == 0 and (v >> 20) & 0xFF == 1 and (v >> 28) & 0xFFFFFFFF == 0xBAD


def test_fw_exit_is_only_for_attack_rows():
    s = c.Scenario("x", c.LS, expect="detect", action="forge", args=("--id", "100"), fw_exit=2)
    assert any("fw_exit is only for attack rows" in p for p in c.validate([s]))


def test_the_keys_baseline_is_a_clean_run_with_keys():
    b = rows("baseline-keys")
    assert b.expect == "none" and b.keys and "lockstep" in b.modes and b.name not in c.BASELINES


def attack_row(**kw):
    base = dict(expect="attack", action="forge", args=("--id", "100"), detector="flags", detected=False,
                effect=False, recovers=True, keys=True, rejects=(("plant", "missing_auth"),), outcome="x")
    base.update(kw)
    return c.Scenario("atk", c.LS, **base)


@pytest.mark.parametrize("change, problem", [
    (dict(detected=None), "states detected, effect and recovers"),
    (dict(effect="a bit"), "states detected, effect and recovers"),
    (dict(outcome=""), "states its outcome"),
    (dict(rejects=()), "must name the rejections"),
    (dict(rejects=(("gw", "missing_auth"),)), "rejects"),
    (dict(rejects=(("plant", "bad_luck"),)), "rejects"),
    (dict(keys=False), "only with keys"),
    (dict(expect="detect"), "only for attack rows"),
    (dict(action="hack"), "action"),
    (dict(pace_ms=5.0, rules=("drop id=0x110",), action=""), "pace_ms"),
])
def test_validate_names_what_is_wrong_in_an_attack_row(change, problem):
    problems = c.validate(list(c.SCENARIOS) + [attack_row(**change)])
    assert any(problem in p for p in problems if p.startswith("atk")), problems


def test_a_well_formed_attack_row_validates():
    assert c.validate(list(c.SCENARIOS) + [attack_row()]) == []


def attack_result(**kw):
    r = {"detected": False, "recovered": True, "max_error_deg": 0.0, "final_t_s": c.DURATION, "problems": [],
         "auth_rejected": {"plant": {"missing_auth": 300, "bad_mac": 0}}}
    r.update(kw)
    return r


@pytest.mark.parametrize("res, problems", [
    (attack_result(), []),
    (attack_result(problems=["not recovered", "fault script exit 1"]), ["fault script exit 1"]),
    (attack_result(detected=True), ["detected True, documented False"]),
    (attack_result(max_error_deg=0.2), ["max error 0.2 deg: effect True, documented False"]),
    (attack_result(final_t_s=11160.0), ["max error 0.0 deg: effect True, documented False"]),
    (attack_result(recovered=False), ["recovered False, documented True"]),
    (attack_result(auth_rejected={"plant": {"missing_auth": 0}}), ["plant counted no missing_auth rejection"]),
    (attack_result(auth_rejected={}), ["plant counted no missing_auth rejection"]),
])
def test_an_attack_row_is_judged_on_its_documented_outcome(res, problems):
    assert c.judge_attack(attack_row(), res) == problems


def test_auth_summary_reads_the_nodes_and_the_gateways_json(tmp_path):
    import json
    (tmp_path / "plant.json").write_text(json.dumps({"auth": {"verified": 16000, "rejected": {"missing_auth": 3}}}))
    (tmp_path / "fw.json").write_text(json.dumps({"cycles": 100, "auth": {"verified": 1, "rejected": {}}}))
    (tmp_path / "gw.json").write_text(json.dumps({"rx_ab": 600, "rx_ba": 300, "fwd_ab": 600}))
    a = c.auth_summary(str(tmp_path))
    assert a == {"auth_rejected": {"plant": {"missing_auth": 3}, "fw": {}},
                 "auth_verified": {"plant": 16000, "fw": 1}, "frames_per_cycle": 9.0}


def test_auth_summary_without_keys_is_empty(tmp_path):
    assert c.auth_summary(str(tmp_path)) == {"auth_rejected": {}, "auth_verified": {}, "frames_per_cycle": None}


def test_the_campaign_key_file_is_private_and_fresh(tmp_path):
    p = tmp_path / "k.txt"
    c.write_key_file(str(p))
    assert stat.S_IMODE(p.stat().st_mode) == 0o600
    lines = [l for l in p.read_text().splitlines() if not l.startswith("#")]
    assert len(lines) == 1 and lines[0].startswith("* ") and len(lines[0].split()[1]) == 32
    q = tmp_path / "k2.txt"
    c.write_key_file(str(q))
    assert q.read_text().splitlines()[1] != p.read_text().splitlines()[1]
    with pytest.raises(FileExistsError):
        c.write_key_file(str(p))


def test_a_keys_row_shows_its_rejections_and_bus_load_in_the_table():
    r = {"fault": "takeover-setpoint-keys", "mode": "lockstep", "detected": False, "latency_cycles": None,
         "latency_s": None, "mode_entered": "maneuver", "max_error_deg": 0.0, "final_error_deg": 0.005,
         "recovered": True, "rows_lost": 0, "ok": True, "problems": [], "keys": True,
         "auth_rejected": {"plant": {"missing_auth": 300, "bad_mac": 0}, "fw": {}}, "frames_per_cycle": 9.08}
    assert c.table_row(r).endswith("  ok  [keys: rejected plant missing_auth=300; 9.08 frames/cycle]")


def test_attack_commands_use_the_attack_scripts_and_the_tools_without_keys(tmp_path):
    bins = {"tether-fault": "/b/tether-fault"}.get
    forge = c.fault_command(rows("takeover-setpoint-keys"), "unix:ctl", "unix:plant", "s", str(tmp_path), [], [], bins)
    assert forge[0].endswith("fault-forge.sh") and forge[1:3] == ["--bus", "unix:ctl"] and "--key-file" not in forge
    fi = c.fault_command(rows("forged-faultinject-keys"), "unix:ctl", "unix:plant", "s", str(tmp_path), [], [], bins)
    assert fi == ["/b/tether-fault", "--bus", "unix:ctl", "res-open"]
    rp = c.fault_command(rows("replay-command"), "unix:ctl", "unix:plant", "s", str(tmp_path), [], [], bins)
    assert rp[0].endswith("fault-replay.sh") and rp[rp.index("--log") + 1] == str(tmp_path / "captured.log")


def test_pacing_holds_simstep_and_its_authenticator_around_the_injection_only():
    (rule,) = c.pace_rules(rows("takeover-setpoint"))
    assert rule.startswith("delay id=0x120/0x7FE ms=5 ")
    assert c.PACE_FROM_S < c.T_INJ < c.PACE_TO_S and f"from_s={c.PACE_FROM_S:g}" in rule and f"to_s={c.PACE_TO_S:g}" in rule
    assert c.pace_rules(rows("sensor-stuck")) == ()
    assert rows("baseline-keys").pace_ms == c.PACE_MS   # the keys baseline shows pacing changes nothing
    # the flood lasts 2 s of wall time: paced, its lockstep run cannot end before the flood does
    assert rows("flood-id0").pace_ms == c.PACE_MS and "realtime" in rows("flood-id0").modes


def test_pacing_on_a_row_that_never_runs_in_lockstep_is_a_problem():
    rt_only = dataclasses.replace(rows("flood-id0"), name="flood-rt", modes=("realtime",))
    assert any("flood-rt: pace_ms" in p for p in c.validate(list(c.SCENARIOS) + [rt_only]))


@pytest.mark.parametrize("value", ["0", "17", "two", "-1"])
def test_jobs_out_of_range_is_a_one_line_error(capsys, value):
    with pytest.raises(SystemExit) as e:
        c.parse_args(["--jobs", value])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--jobs" in err[0] and value in err[0]


def test_parallel_scenarios_run_after_the_baseline_and_print_in_table_order(tmp_path, monkeypatch, capsys):
    import threading
    import time
    started, lock = [], threading.Lock()
    names = ["baseline", "sensor-stuck", "flip-sensor"]

    def fake_run(rig, s, mode, base):
        with lock:
            started.append((s.name, base is not None))
        if s.name == "baseline":
            d = os.path.join(rig.out, mode, s.name)
            os.makedirs(d)
            with open(os.path.join(d, "plant.csv"), "w") as f:
                f.write("t_s,theta_deg\n0,-82.82\n")
        time.sleep(0.2 if s.name == "sensor-stuck" else 0.0)   # the first one finishes last
        return {"fault": s.name, "mode": mode, "ok": True}

    monkeypatch.setattr(c, "run", fake_run)
    monkeypatch.setattr(c.bins, "find_or_build", lambda b, p: {k: "/bin/true" for k in b})
    monkeypatch.setattr(c, "table_row", lambda r: r["fault"])
    monkeypatch.setattr(c, "terminate_on_sigterm", lambda: None)
    rc = c.main(["--mode", "lockstep", "--quick", "--jobs", "2", "--out", str(tmp_path)])
    assert rc == 0
    assert started[0] == ("baseline", False)
    assert sorted(started[1:]) == [("flip-sensor", True), ("sensor-stuck", True)]
    rows = [line for line in capsys.readouterr().out.splitlines() if line in names]
    assert rows == names


def test_with_the_mintime_law_every_fault_time_moves_into_the_maneuver():
    # The minimum-time maneuver from -82.82 deg ends at about 2300 s: with --law mintime the
    # injection, clearing, every rule's from_s/to_s and the pacing window move by the same
    # shift, the faults start during its coast arc, and nothing else in the table changes but the
    # real-time bound of the rows in MINTIME_NO_RT_BOUND (a frozen plant longer than the maneuver).
    try:
        table = c.use_law("mintime")
        assert c.LAW == "mintime"
        assert c.T_INJ == 1000.0 and c.T_CLR == 4000.0
        assert c.T_INJ < 2000.0 and c.T_CLR - c.T_INJ == 3000.0
        assert c.pace_rules(next(s for s in table if s.pace_ms)) == (
            f"delay id=0x120/0x7FE ms={c.PACE_MS:g} from_s=0 to_s=7000",)
        assert c.validate(table) == []
        assert [s.name for s in table] == [s.name for s in c.SCENARIOS]
        for s, base in zip(table, c.SCENARIOS):
            assert dataclasses.replace(s, rules=base.rules, bound_rt_deg=base.bound_rt_deg) == base
            assert s.bound_rt_deg == (None if s.name in c.MINTIME_NO_RT_BOUND else base.bound_rt_deg)
            for r, r0 in zip(s.rules, base.rules):
                assert r == c.retime_rule(r0, -9000.0)
        drop = next(s for s in table if s.name == "drop-setpoint")
        assert drop.rules == ("drop id=0x100 from_s=1000 to_s=4000",)
    finally:
        assert c.use_law("eq13") is c.SCENARIOS
    assert c.LAW == "eq13" and c.T_INJ == 10000.0 and c.T_CLR == 13000.0


def test_retime_rule_moves_only_the_times():
    assert c.retime_rule("delay id=0x110/0x7FC ms=20 jitter_ms=5 from_s=10000 to_s=10600", -9000.0) == \
        "delay id=0x110/0x7FC ms=20 jitter_ms=5 from_s=1000 to_s=1600"
    assert c.retime_rule("flip id=0x110 bits=1 n=5", -9000.0) == "flip id=0x110 bits=1 n=5"
