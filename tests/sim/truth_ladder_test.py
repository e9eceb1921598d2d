#!/usr/bin/python3
"""tether-sim and the truth plant's effects (real binary):
  * `ladder --json`: the paper's three maneuvers on every rung; the paper's rung reproduces the
    paper-case numbers, each rung names its effects in "physics", and the truth's resistance at
    the target follows the effect's scaling law (hand derivation, not the program's);
  * the text table has one Markdown row per rung and maneuver;
  * `maneuver`/`natural`/`gains --json` carry the "physics" key;
  * bad requests are one "tether-sim: error:" line with the documented exit code.
Usage: truth_ladder_test.py PATH_TO_TETHER_SIM
"""
import json
import math
import subprocess
import sys

failures = []


def check(what, ok, detail=""):
    print(("ok: " if ok else "FAIL: ") + what + ("" if ok else f" ({detail})"))
    if not ok:
        failures.append(what)


def run(sim, *args):
    return subprocess.run([sim, *args], capture_output=True, text=True, timeout=120)


def main():
    sim = sys.argv[1]
    r = run(sim, "ladder", "--json")
    check("ladder --json exits 0", r.returncode == 0, r.stderr)
    j = json.loads(r.stdout)
    rows = j["rows"]
    check("27 rows: 9 rungs x 3 maneuvers", len(rows) == 27, len(rows))
    paper = [x for x in rows if x["physics"] == []]
    check("the paper's rung has 3 rows", len(paper) == 3, len(paper))
    # Paper cases at dt = 1 s (README): 14.54 h, 15.98 h, 2.48 h; all settle.
    for row, settle_h in zip(paper, (14.54, 15.98, 2.48)):
        check(f"paper rung {row['from_deg']} -> {row['to_deg']} settles in {settle_h} h",
              row["settled"] and abs(row["settle_time_h"] - settle_h) < 0.02, row)
        check("paper rung: truth and model need the same Res_u",
              row["truth_target_res_u_ohm"] == row["model_target_res_u_ohm"], row)
    # Hand derivation: corotation scales the ED terms at rest by k = 1 - w_E/w, so the truth
    # holds the target at k (Res_u* + Res_i) - Res_i.
    w = math.sqrt(3.986004418e14 / 7671.0e3 ** 3)
    k = 1.0 - 7.2921150e-5 / w
    res_i = 27.4e-9 * 5000.0 / (math.pi * 1e-6)
    rot = [x for x in rows if x["physics"] == ["corotating_plasma"]]
    check("the corotating rung has 3 rows", len(rot) == 3, len(rot))
    for row in rot:
        want = k * (row["model_target_res_u_ohm"] + res_i) - res_i
        check(f"corotating truth Res_u at {row['to_deg']} deg = k (Res_u* + Res_i) - Res_i",
              abs(row["truth_target_res_u_ohm"] - want) < 1e-6 * want, (row, want))
    # Tip mass m_t: the ED terms divided by I/I_0 = 1 + 3 m_t/m_c.
    m_c = 2700.0 * math.pi * 1e-6 * 5000.0
    tip = [x for x in rows if x["physics"] == ["tip_mass"]]
    check("the tip-mass rung has 3 rows", len(tip) == 3, len(tip))
    for row in tip:
        want = (row["model_target_res_u_ohm"] + res_i) / (1.0 + 3.0 * 1.0 / m_c) - res_i
        check(f"tip-mass truth Res_u at {row['to_deg']} deg = (Res_u* + Res_i) I_0/I - Res_i",
              abs(row["truth_target_res_u_ohm"] - want) < 1e-6 * want, (row, want))
    # Tether temperature: Res_i(T) = Res_i0 (1 + 0.0039 (T - 293.15)) over the run, away from the
    # model's fixed Res_i; the range follows the temperature range by that law.
    hot = [x for x in rows if x["physics"] == ["tether_temperature"]]
    check("the tether-temperature rung has 3 rows", len(hot) == 3, len(hot))
    for row in hot:
        want = res_i * (1.0 + 0.0039 * (row["max_tether_temp_K"] - 293.15))
        check(f"tether-temperature rung {row['from_deg']}: max Res_i follows max T",
              abs(row["max_res_i_ohm"] - want) < 1e-9 * want, (row, want))
        check(f"tether-temperature rung {row['from_deg']}: Res_i rises above the model's by > 10 %",
              row["max_res_i_ohm"] > 1.1 * res_i, row)
    bank = [x for x in rows if x["physics"] == ["bank_heat"]]
    check("the bank-heat rung has 3 rows", len(bank) == 3, len(bank))
    for row in bank:
        check(f"bank-heat rung {row['from_deg']}: the bank stays below its 473.15 K limit",
              293.15 <= row["max_bank_temp_K"] < 473.15, row)
        check(f"bank-heat rung {row['from_deg']}: Res_i fixed", row["min_res_i_ohm"] == row["max_res_i_ohm"], row)
    # Centred tilted dipole: B_n = B cos(tilt), the ED terms scale by cos^2(tilt); tilt from
    # IGRF-14 2025's g10, g11, h11.
    c2 = 29350.0 ** 2 / (29350.0 ** 2 + 1410.3 ** 2 + 4545.5 ** 2)
    tilt = [x for x in rows if x["physics"] == ["tilted_dipole"]]
    check("the tilted-dipole rung has 3 rows", len(tilt) == 3, len(tilt))
    for row in tilt:
        want = c2 * (row["model_target_res_u_ohm"] + res_i) - res_i
        check(f"tilted-dipole truth Res_u at {row['to_deg']} deg = cos^2(tilt) (Res_u* + Res_i) - Res_i",
              abs(row["truth_target_res_u_ohm"] - want) < 1e-6 * want, (row, want))
    off = [x for x in rows if x["physics"] == ["tilted_dipole", "dipole_offset"]]
    check("the offset-dipole rung has 3 rows", len(off) == 3, len(off))
    oml = [x for x in rows if x["physics"] == ["oml_current"]]
    check("the OML rung has 3 rows, no Eq. 11 truth resistance",
          len(oml) == 3 and all(x["truth_target_res_u_ohm"] is None for x in oml), oml)
    both = [x for x in rows if x["physics"] == ["corotating_plasma", "tilted_dipole", "dipole_offset",
                                                 "oml_current", "tip_mass", "tether_temperature", "bank_heat"]]
    check("the all-effects rung has 3 rows", len(both) == 3, len(both))

    r = run(sim, "ladder", "--hours", "3")
    lines = [x for x in r.stdout.splitlines() if x.startswith("| ") and "->" in x]
    check("text table: 27 Markdown rows", r.returncode == 0 and len(lines) == 27, r.stdout)

    for args, want in (
            (("maneuver", "--from", "-82.82", "--hours", "1", "--json"), []),
            (("maneuver", "--from", "-82.82", "--hours", "1", "--json", "--set", "field.corotating_plasma=1"),
             ["corotating_plasma"]),
            (("natural", "--days", "0.1", "--json", "--set", "tether.tip_mass_kg=2"), ["tip_mass"]),
            (("gains", "--from", "-82.82", "--to", "-14.08", "--json"), [])):
        r = run(sim, *args)
        ok = r.returncode == 0
        got = json.loads(r.stdout).get("physics") if ok else None
        check(f"{' '.join(args)}: physics = {want}", ok and got == want, (r.returncode, got, r.stderr))
    r = run(sim, "maneuver", "--from", "-82.82", "--hours", "2", "--json", "--set", "tether.thermal=1")
    jt = json.loads(r.stdout) if r.returncode == 0 else {}
    check("maneuver --json with the tether temperature: T range from 293.15 K, Res_i by the 0.39 %/K law",
          r.returncode == 0 and jt["min_tether_temp_K"] <= 293.15 < jt["max_tether_temp_K"]
          and abs(jt["max_res_i_ohm"] - res_i * (1 + 0.0039 * (jt["max_tether_temp_K"] - 293.15))) < 1e-9 * res_i
          and jt["max_bank_power_W"] > 0 and jt["derated_s"] == 0 and jt["max_bank_temp_K"] == 293.15, (r.stderr, jt))
    r = run(sim, "maneuver", "--from", "-82.82", "--hours", "1", "--set", "field.corotating_plasma=1")
    check("maneuver text names the effect", "truth plant effects on" in r.stdout and
          "corotating_plasma" in r.stdout, r.stdout)

    for args, code in ((("ladder", "--tip-mass-kg", "0"), 2), (("ladder", "--tip-mass-kg", "-1"), 2),
                       (("ladder", "--set", "orbit.eccentricity=0.01"), 3), (("ladder", "--hours", "nan"), 2),
                       (("maneuver", "--from", "-82.82", "--set", "field.corotating_plasma=2"), 2),
                       (("maneuver", "--from", "-82.82", "--set", "field.corotating_plasma=0.5"), 2),
                       (("maneuver", "--from", "-82.82", "--set", "tether.tip_mass_kg=-1"), 2),
                       (("natural", "--days", "0.1", "--set", "tether.thermal=1"), 2),
                       (("maneuver", "--from", "-82.82", "--set", "tether.thermal=2"), 2),
                       (("maneuver", "--from", "-82.82", "--set", "actuator.bank_max_K=300"), 2)):
        r = run(sim, *args)
        err = r.stderr.splitlines()
        check(f"{' '.join(args)}: exit {code}, one error line",
              r.returncode == code and len(err) == 1 and err[0].startswith("tether-sim: error: "),
              (r.returncode, r.stderr))

    if failures:
        print(f"{len(failures)} check(s) failed")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
