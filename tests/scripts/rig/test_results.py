import math

from rig.results import load_json, num, read_csv


def test_read_csv_drops_a_truncated_last_row(tmp_path):
    p = tmp_path / "fw.csv"
    p.write_text("t_s,mode,fault_flags\n0,maneuver,0\n10,safe,4\n20,man")
    rows = read_csv(str(p))
    assert [r["t_s"] for r in rows] == ["0", "10"]
    assert rows[1] == {"t_s": "10", "mode": "safe", "fault_flags": "4"}


def test_read_csv_keeps_every_row_when_asked(tmp_path):
    p = tmp_path / "plant.csv"
    p.write_text("a,b\n1,2\n3\n")
    assert len(read_csv(str(p), complete_only=False)) == 2


def test_read_csv_of_a_missing_file_is_empty(tmp_path):
    assert read_csv(str(tmp_path / "none.csv")) == []


def test_load_json_returns_none_for_missing_or_broken_files(tmp_path):
    good, bad = tmp_path / "good.json", tmp_path / "bad.json"
    good.write_text('{"settle_time_s": 52337, "min_res_u_ohm": 106.49, "max_res_u_ohm": null}\n')
    bad.write_text('{"settle_time_s": ')
    assert load_json(str(good)) == {"settle_time_s": 52337, "min_res_u_ohm": 106.49, "max_res_u_ohm": None}
    assert load_json(str(bad)) is None
    assert load_json(str(tmp_path / "none.json")) is None


def test_num_is_nan_for_text_that_is_no_number():
    assert num("1.5") == 1.5
    assert math.isnan(num("")) and math.isnan(num(None)) and math.isnan(num("nan"))
