"""scripts/hil.sh's summary: settle time and Res_u range come from the plant's JSON summary."""
import json

from rig import hil


def write_run(tmp_path, plant_json, thetas=(-82.82, -14.2, -14.08)):
    rows = ["t_s,sample,theta_deg,res_applied_ohm,open_circuit,ctl_mode"]
    rows += [f"{i * 10},{i},{th},500,0,maneuver" for i, th in enumerate(thetas)]
    (tmp_path / "plant.csv").write_text("\n".join(rows) + "\n")
    (tmp_path / "controller.csv").write_text("t_s\n0\n10\n")
    (tmp_path / "plant.json").write_text(json.dumps(plant_json))
    (tmp_path / "controller.json").write_text(json.dumps({"cycle_slips": 2}))


def summary(tmp_path):
    return hil.summarize(str(tmp_path), "unix:x", -82.82, -14.08, 1.7e-4, 1.0, 3.5, True, None)


def test_settle_time_and_res_u_range_are_the_plants(tmp_path):
    write_run(tmp_path, {"settle_time_s": 10, "min_res_u_ohm": 106.49, "max_res_u_ohm": 545.364,
                         "frames_rejected": 0, "samples_skipped": 0, "controller_mode": "maneuver"})
    s = summary(tmp_path)
    assert s["settled"] and s["settle_time_h"] == 10 / 3600.0
    assert (s["min_res_u_ohm"], s["max_res_u_ohm"]) == (106.49, 545.364)
    assert s["cycle_slips"] == 2 and s["plant_rows"] == 3 and s["controller_rows"] == 2
    assert abs(s["final_error_deg"]) < 1e-9 and s["mode"] == "lockstep" and s["time_scale"] is None
    lines = hil.summary_lines(s)
    assert lines[1] == "  settle time (within 0.1 deg of -14.08 deg): 0.00 h"
    assert lines[3] == "  Res_u range 106.5 .. 545.4 Ohm"


def test_outside_the_band_at_the_end_is_not_settled(tmp_path):
    write_run(tmp_path, {"settle_time_s": 20, "min_res_u_ohm": None, "max_res_u_ohm": None})
    s = summary(tmp_path)
    assert not s["settled"] and s["settle_time_h"] is None
    lines = hil.summary_lines(s)
    assert lines[1].endswith("not settled") and lines[3] == "  Res_u range n/a .. n/a Ohm"


def test_the_summary_keys_stay_those_of_hil_json(tmp_path):
    write_run(tmp_path, {"settle_time_s": 10})
    assert list(summary(tmp_path)) == [
        "settle_time_h", "settled", "final_theta_deg", "final_error_deg", "min_res_u_ohm", "max_res_u_ohm",
        "cycle_slips", "bus", "wall_s", "mode", "time_scale", "from_deg", "to_deg", "wn_rad_s", "zeta",
        "sim_time_h", "plant_rows", "controller_rows", "frames_rejected_by_plant", "samples_skipped",
        "controller_final_mode", "out_dir", "plant_csv", "controller_csv", "bus_log", "plot",
        "physics", "model_mismatch", "law", "saturated_s", "mintime_plans", "worst_exec_us",
        "ed_scale_corrections", "ed_scale", "ed_scale_estimate", "sample_age_s"]


def test_the_controllers_ed_scale_and_sample_age_are_passed_on(tmp_path):
    write_run(tmp_path, {"settle_time_s": 10})
    age = {"p50": 4.5, "p99": 9.0, "max": 9.5}
    (tmp_path / "controller.json").write_text(json.dumps(
        {"cycle_slips": 0, "ed_scale_corrections": 2, "ed_scale": 0.81, "ed_scale_estimate": 0.812,
         "sample_age_s": age}))
    s = summary(tmp_path)
    assert (s["ed_scale_corrections"], s["ed_scale"], s["ed_scale_estimate"]) == (2, 0.81, 0.812)
    assert s["sample_age_s"] == age
    (tmp_path / "controller.json").write_text(json.dumps({"cycle_slips": 0}))  # lockstep: no age
    s = summary(tmp_path)
    assert s["sample_age_s"] is None and s["ed_scale"] is None


def test_the_summary_names_the_truth_effects_and_the_model_truth_mismatch(tmp_path):
    write_run(tmp_path, {"settle_time_s": 10, "physics": ["corotating_plasma"],
                         "model_mismatch": {"tether.length_m": {"model": 5000.0, "truth": 5500.0}}})
    s = summary(tmp_path)
    assert s["physics"] == ["corotating_plasma"]
    lines = hil.summary_lines(s)
    assert "  truth plant effects: corotating_plasma" in lines
    assert "  model/truth mismatch: tether.length_m truth 5500, model 5000" in lines
    write_run(tmp_path, {"settle_time_s": 10, "physics": [], "model_mismatch": {}})
    lines = hil.summary_lines(summary(tmp_path))
    assert "  truth plant effects: none (the paper's physics)" in lines
    assert "  model/truth mismatch: none (the controller's model is the truth)" in lines
    write_run(tmp_path, {"settle_time_s": 10})  # an older plant without the keys
    lines = hil.summary_lines(summary(tmp_path))
    assert "  truth plant effects: n/a" in lines and "  model/truth mismatch: n/a" in lines


def test_hil_command_line_errors_are_one_line_and_exit_2(capsys):
    import pytest
    with pytest.raises(SystemExit) as e:
        hil.main(["--out", "x"])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hil: ")
