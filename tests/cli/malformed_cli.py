#!/usr/bin/python3
"""Table-driven malformed-input test for every tether-hil program (real binaries).

Each case runs one program with malformed arguments or a malformed config file and expects:
  * a non-zero exit, not by a signal (WIFSIGNALED) and without a core file;
  * no sanitizer report, no "terminate called" (uncaught exception);
  * a clear error on stderr: exactly one non-empty line, or a first line naming the program;
  * no hang: every case is killed (with its process group) after CASE_TIMEOUT_S.
Good invocations (--help) must exit 0 with something on stdout.
Every failing case is printed with its exact command line and symptom; the test fails if any does.
Usage: malformed_cli.py --bin NAME=PATH [--bin NAME=PATH ...]
"""
import concurrent.futures
import os
import shlex
import signal
import subprocess
import sys
import tempfile
import time

CASE_TIMEOUT_S = 3.0  # an argument error needs milliseconds, also under ASan (startup < 0.5 s)
WORKERS = 6     # most of a hung case is sleeping
HUGE = "9" * 100000  # below MAX_ARG_STRLEN (128 KiB)
BUS = "mem:cli-test"  # valid spec, in-process bus: a program that accepts the bad value runs on

CRASH_MARKERS = ("AddressSanitizer", "UndefinedBehaviorSanitizer", "runtime error:",
                 "LeakSanitizer", "terminate called", "Segmentation fault", "core dumped")


def write_fixtures(d):
    files = {
        "syntax.toml": "[orbit\nradius_m = \n",
        "unknown_section.toml": "[nosuch]\nx = 1\n",
        "unknown_key.toml": "[orbit]\nbogus_m = 1\n",
        "nan.toml": "[tether]\nlength_m = nan\n",
        "inf.toml": "[tether]\nlength_m = inf\n",
        "range.toml": "[tether]\nlength_m = -5\n",
        "string.toml": "[tether]\nlength_m = \"5000\"\n",
        "bool.toml": "[tether]\nlength_m = true\n",
        "toplevel.toml": "length_m = 5000\n",
        "huge.toml": "[tether]\nlength_m = " + HUGE + "\n",
    }
    for name, text in files.items():
        with open(os.path.join(d, name), "w") as f:
            f.write(text)
    junk = bytes((i * 193 + 7) % 256 for i in range(4096)) + b"\x00\xff\xfe[[[\"\n"
    with open(os.path.join(d, "junk.toml"), "wb") as f:
        f.write(junk)
    with open(os.path.join(d, "junk.log"), "wb") as f:
        f.write(junk)
    os.mkdir(os.path.join(d, "a_directory"))
    return d


def config_cases(prog, pre, post, d):
    """Malformed config files and --set overrides for a program that takes --config/--set."""
    cfg = lambda n: os.path.join(d, n)
    cases = []
    for n in ("syntax.toml", "unknown_section.toml", "unknown_key.toml", "nan.toml", "inf.toml",
              "range.toml", "string.toml", "bool.toml", "toplevel.toml", "huge.toml", "junk.toml"):
        cases.append((f"config {n}", prog, pre + ["--config", cfg(n)] + post))
    cases += [
        ("config missing file", prog, pre + ["--config", cfg("no_such.toml")] + post),
        ("config is a directory", prog, pre + ["--config", cfg("a_directory")] + post),
        ("config empty path", prog, pre + ["--config", ""] + post),
        ("config missing value", prog, pre + post + ["--config"]),
        ("set unknown key", prog, pre + ["--set", "orbit.bogus_m=1"] + post),
        ("set unknown section", prog, pre + ["--set", "nosuch.x=1"] + post),
        ("set no section", prog, pre + ["--set", "length_m=5000"] + post),
        ("set no '='", prog, pre + ["--set", "tether.length_m"] + post),
        ("set non-numeric", prog, pre + ["--set", "tether.length_m=abc"] + post),
        ("set nan", prog, pre + ["--set", "tether.length_m=nan"] + post),
        ("set inf", prog, pre + ["--set", "tether.length_m=inf"] + post),
        ("set out of range", prog, pre + ["--set", "tether.length_m=-5"] + post),
        ("set trailing junk", prog, pre + ["--set", "tether.length_m=5000x"] + post),
        ("set empty", prog, pre + ["--set", ""] + post),
        ("set huge", prog, pre + ["--set", "tether.length_m=" + HUGE] + post),
        ("set binary", prog, pre + ["--set", "tether.\x01\x7f\xc3=\x02"] + post),
        ("set invalid combination", prog, pre + ["--set", "orbit.radius_m=6.4e6"] + post),
    ]
    return cases


def numeric_cases(prog, pre, opt, post, extra_bad=(), integer=False):
    # config.hpp: the tools' numeric options are strict decimal (no hex, nan, inf, trailing junk);
    # integer options may take CLI11's 0x form, but not a fraction.
    bad = ["abc", "nan", "inf", "", HUGE]  # kept short: every case is a process, also under ASan
    bad += ["1.5"] if integer else ["0x10"]
    bad += list(extra_bad)
    return [(f"{opt} {v[:12]!r}", prog, pre + [opt, v] + post) for v in bad]


def build_cases(d):
    c = []
    S = "tether-sim"
    needs = {"equilibria": ["--res-u", "545.8"], "resistance": ["--theta", "-30"], "natural": [],
             "maneuver": ["--from", "-82.82"], "phase": ["--csv", os.path.join(d, "phase.csv")],
             "gains": ["--from", "-82.82", "--to", "-30"], "params": []}
    for sub, req in needs.items():
        c.append((f"{sub} unknown option", S, [sub] + req + ["--no-such-option"]))
    c.append(("no subcommand", S, []))
    c.append(("unknown subcommand", S, ["nosuch"]))
    c.append(("unknown top option", S, ["--no-such-option"]))
    # every case gives the subcommand's required options, so that it is the malformed part
    # (not a missing option) that has to be reported
    eq = ["equilibria", "--res-u", "545.8"]
    man = ["maneuver", "--from", "-82.82"]
    c += config_cases(S, eq, [], d)
    c += [cs for cs in config_cases(S, man, [], d) if cs[0] in ("config syntax.toml", "set nan")]
    c += numeric_cases(S, ["equilibria"], "--res-u", [], ["-1", "1e12"])
    c += numeric_cases(S, ["resistance"], "--theta", [], ["500"])
    c += numeric_cases(S, ["maneuver"], "--from", [], ["500", "-181"])
    c += numeric_cases(S, man, "--to", [], ["500"])
    c += numeric_cases(S, ["natural"], "--from", [], ["181"])
    c += numeric_cases(S, ["natural"], "--days", [], ["0", "-1", "4000"])
    c += numeric_cases(S, ["natural"], "--rtol", [], ["0", "1"])
    c += numeric_cases(S, ["natural"], "--sample-every", [], ["0", "-1"])
    c += numeric_cases(S, ["gains", "--to", "-10"], "--from", [], ["999"])
    c += numeric_cases(S, ["phase", "--csv", os.path.join(d, "phase.csv")], "--res-u", [], ["-1"])
    c.append(("maneuver --from missing value", S, ["maneuver", "--from"]))
    c.append(("maneuver --csv into a directory", S, man + ["--csv", os.path.join(d, "a_directory")]))
    c.append(("maneuver --csv in a missing directory", S, man + ["--csv", os.path.join(d, "no/such/x.csv")]))
    c.append(("phase without --csv", S, ["phase"]))

    P = "tether-plant"
    base = ["--bus", BUS]
    c.append(("unknown option", P, base + ["--no-such-option"]))
    c.append(("positional junk", P, base + ["junk"]))
    c.append(("--bus missing value", P, ["--bus"]))
    c.append(("no --bus", P, []))
    for spec in ("", "nosuchif0", "bogus:x", "unix:", "mem:", "unix:" + "x" * 300, "\x01\x02"):
        c.append((f"bad bus {spec[:12]!r}", P, ["--bus", spec]))
    c += config_cases(P, base, [], d)
    c += numeric_cases(P, base, "--time-scale", [], ["0", "-1"])
    c += numeric_cases(P, base, "--from", [], ["500"])
    c += numeric_cases(P, base, "--duration-s", [], ["-1"])
    c += numeric_cases(P, base, "--progress-s", [], ["-1"])
    c += numeric_cases(P, base, "--rate-deg-s", [], ["5", "-1.5"])
    # --fault KIND[:VALUE]@START_S[+DURATION_S] (plant/fault_schedule.hpp)
    for spec in ("", "dropout", "dropout@", "dropout@-1", "dropout@5+-1", "dropout@5+x", "nosuch@5",
                 "all@5", "stuck@5", "stuck:4@5", "stuck:nan@5", "noise:2@5", "drift:1@5",
                 "res-stuck:1e9@5", "hold:1@5", "dropout@inf", "dropout@0x10", HUGE + "@5"):
        c.append((f"bad --fault {spec[:14]!r}", P, base + ["--fault", spec]))
    c.append(("--fault missing value", P, base + ["--fault"]))
    c.append(("bad --log-level", P, base + ["--log-level", "loud"]))
    c.append(("--csv into a directory", P, base + ["--csv", os.path.join(d, "a_directory")]))
    c.append(("--csv in a missing directory", P, base + ["--csv", os.path.join(d, "no/such/x.csv")]))
    c.append(("--json-summary into a directory", P, base + ["--json-summary", os.path.join(d, "a_directory")]))

    F = "tether-fw"
    c.append(("unknown option", F, base + ["--no-such-option"]))
    c.append(("positional junk", F, base + ["junk"]))
    c.append(("--bus missing value", F, ["--bus"]))
    c.append(("no --bus", F, []))
    for spec in ("", "nosuchif0", "bogus:x", "unix:", "mem:", "\x01\x02"):
        c.append((f"bad bus {spec[:12]!r}", F, ["--bus", spec]))
    c += config_cases(F, base, [], d)
    c += numeric_cases(F, base, "--time-scale", [], ["0", "-1"])
    c += numeric_cases(F, base, "--target", [], ["500", "0"])  # 0 deg: not a stable equilibrium
    c += numeric_cases(F, base, "--wn", [], ["-1", "1"])
    c += numeric_cases(F, base, "--zeta", [], ["-1", "100"])
    c += numeric_cases(F, base, "--duration-s", [], ["-1"])
    c += numeric_cases(F, base, "--step-timeout-s", [], ["-1"])
    c += numeric_cases(F, base, "--heartbeat-timeout-s", [], ["-1"])
    c += numeric_cases(F, base, "--stale-cycles", [], ["-1"], integer=True)
    c += numeric_cases(F, base, "--recover-cycles", [], ["-1"], integer=True)
    c += numeric_cases(F, base + ["--rt"], "--rt-priority", [], ["-1", "1000"], integer=True)
    c += numeric_cases(F, base, "--spin-us", [], ["-1", "100001"], integer=True)
    # A spin not shorter than the loop period (1 ms at --time-scale 1000).
    c.append(("--spin-us of a whole period", F, base + ["--time-scale", "1000", "--spin-us", "1000"]))
    for m in ("bogus", "", "HOLDX", "\x01"):
        c.append((f"bad --mode {m!r}", F, base + ["--mode", m]))
    c.append(("bad --log-level", F, base + ["--log-level", "loud"]))
    c.append(("--csv into a directory", F, base + ["--csv", os.path.join(d, "a_directory")]))
    c.append(("--state-file is a directory", F, base + ["--state-file", os.path.join(d, "a_directory")]))
    # A state file with junk in it is not refused: tether-fw starts in STANDBY with one warning
    # (tests/firmware/state_file_test.cpp).

    C = "tether-cmd"
    c.append(("no subcommand", C, ["--bus", BUS]))
    c.append(("unknown subcommand", C, ["--bus", BUS, "nosuch"]))
    c.append(("unknown option", C, ["--bus", BUS, "--no-such-option", "status"]))
    c.append(("--bus missing value", C, ["--bus"]))
    for spec in ("", "nosuchif0", "bogus:x", "unix:"):
        c.append((f"bad bus {spec[:12]!r}", C, ["--bus", spec, "mode", "hold"]))
    for v in ("abc", "nan", "inf", "500", "", HUGE):
        c.append((f"target {v[:12]!r}", C, ["--bus", BUS, "target", v]))
    c.append(("target missing value", C, ["--bus", BUS, "target"]))
    for m in ("bogus", "", "\x01"):
        c.append((f"mode {m!r}", C, ["--bus", BUS, "mode", m]))
    c.append(("mode missing value", C, ["--bus", BUS, "mode"]))
    c += numeric_cases(C, ["--bus", BUS, "gains"], "--wn", ["--zeta", "1"], ["-1"])
    c += numeric_cases(C, ["--bus", BUS, "gains", "--wn", "1e-4"], "--zeta", [], ["-1"])
    c += numeric_cases(C, ["--bus", BUS], "--timeout-s", ["status"], ["-1"])
    c += numeric_cases(C, ["--bus", BUS, "--timeout-s", "0.5", "status", "--follow"], "--interval-s", [], ["-1"])

    G = "tether-gw"
    gb = ["--a", "mem:cli-a", "--b", "mem:cli-b"]
    c.append(("unknown option", G, gb + ["--no-such-option"]))
    c.append(("no buses", G, []))
    c.append(("--a missing value", G, ["--a"]))
    c.append(("same bus twice", G, ["--a", "mem:cli-a", "--b", "mem:cli-a"]))
    for spec in ("", "nosuchif0", "bogus:x", "unix:"):
        c.append((f"bad bus {spec[:12]!r}", G, ["--a", spec, "--b", "mem:cli-b"]))
    for r in ("garbage", "drop id=0x101 p=2", "drop id=zz", "delay id=0x101 ms=nan", "drop p=nan",
              "", HUGE, "\x01\x02"):
        c.append((f"bad --rule {r[:16]!r}", G, gb + ["--rule", r]))
    for a in ("garbage", "nan ab 100#00", "10 xy 100#00", "10 ab ZZZ#00", "-1 ab 100#00", ""):
        c.append((f"bad --at {a[:16]!r}", G, gb + ["--at", a]))
    c += numeric_cases(G, gb, "--seed", [], ["-1"], integer=True)
    c += numeric_cases(G, gb, "--max-queue", [], ["0", "-1"], integer=True)
    c += numeric_cases(G, gb, "--stats-every-s", [], ["-1"])
    c.append(("--control in a missing directory", G, gb + ["--control", os.path.join(d, "no/such/sock")]))
    c.append(("ctl missing arguments", G, ["ctl"]))
    c.append(("ctl to a missing socket", G, ["ctl", os.path.join(d, "no_such_sock"), "stats"]))
    c.append(("ctl to a directory", G, ["ctl", os.path.join(d, "a_directory"), "stats"]))
    c += numeric_cases(G, ["ctl", os.path.join(d, "no_such_sock"), "stats"], "--timeout-ms", [], ["-1"], integer=True)

    U = "tether-canutil"
    c.append(("no subcommand", U, []))
    c.append(("unknown subcommand", U, ["nosuch"]))
    required = {"send": ["123#00"], "dump": [], "replay": [os.path.join(d, "junk.log")], "flood": ["--id", "0x123"],
                "spoof": ["--id", "0x100"]}
    for sub in ("send", "dump", "replay", "flood", "spoof"):
        c.append((f"{sub} unknown option", U, [sub, BUS] + required[sub] + ["--no-such-option"]))
        c.append((f"{sub} missing bus", U, [sub]))
    for fr in ("ZZZ#00", "123#GG", "123#001", "123#00112233445566778899", "20000000000#00",
               "123", "#00", "", HUGE, "\x01#\x02"):
        c.append((f"send bad frame {fr[:14]!r}", U, ["send", BUS, fr]))
    for spec in ("", "nosuchif0", "bogus:x", "unix:"):
        c.append((f"send bad bus {spec[:12]!r}", U, ["send", spec, "123#00"]))
        c.append((f"dump bad bus {spec[:12]!r}", U, ["dump", spec, "--count", "1"]))
    c += numeric_cases(U, ["send", BUS, "123#00"], "--count", [], ["0", "-1"], integer=True)
    c += numeric_cases(U, ["send", BUS, "123#00"], "--gap-ms", [], ["-1"])
    c += numeric_cases(U, ["dump", BUS], "--duration-s", [], ["-1"])
    c.append(("dump bad --id", U, ["dump", BUS, "--id", "zz", "--count", "1"]))
    c.append(("replay missing file", U, ["replay", BUS, os.path.join(d, "no_such.log")]))
    c.append(("replay a directory", U, ["replay", BUS, os.path.join(d, "a_directory")]))
    c.append(("replay binary junk", U, ["replay", BUS, os.path.join(d, "junk.log")]))
    c += numeric_cases(U, ["flood", BUS, "--id", "0x123", "--duration-s", "0.1"], "--rate-hz", [], ["-1"])  # 0 = as fast as possible (documented)
    c += numeric_cases(U, ["flood", BUS, "--id", "0x123", "--rate-hz", "10"], "--duration-s", [], ["-1"])
    c.append(("flood --len 9", U, ["flood", BUS, "--id", "0x123", "--len", "9", "--duration-s", "0.1"]))
    c.append(("flood bad --id", U, ["flood", BUS, "--id", "zz", "--duration-s", "0.1"]))
    c.append(("spoof bad --id", U, ["spoof", BUS, "--id", "zz", "--count", "1"]))
    c.append(("spoof unknown frame id", U, ["spoof", BUS, "--id", "0x7ff", "--count", "1"]))
    c += numeric_cases(U, ["spoof", BUS, "--id", "0x100"], "--timeout-s", [], ["-1"])

    T = "tether-fault"
    c.append(("no kind", T, ["--bus", BUS]))
    c.append(("unknown kind", T, ["--bus", BUS, "nosuch"]))
    c.append(("unknown option", T, ["--bus", BUS, "--no-such-option", "nan"]))
    c.append(("--value missing value", T, ["--bus", BUS, "stuck", "--value"]))
    for spec in ("", "nosuchif0", "bogus:x", "unix:"):
        c.append((f"bad bus {spec[:12]!r}", T, ["--bus", spec, "nan"]))
    c += numeric_cases(T, ["--bus", BUS, "stuck"], "--value", [])
    c += numeric_cases(T, ["--bus", BUS, "stuck"], "--value-deg", [])
    c += numeric_cases(T, ["--bus", BUS, "res-stuck"], "--value", [], ["-1"])
    c += numeric_cases(T, ["--print", "nan"], "--counter", [], ["-1", "16"], integer=True)
    c.append(("empty kind", T, ["--bus", BUS, ""]))
    c.append(("huge kind", T, ["--bus", BUS, HUGE]))

    D = "tether_dbc_gen"
    c.append(("unknown option", D, ["--no-such-option"]))
    c.append(("--output missing value", D, ["--output"]))
    c.append(("--check missing value", D, ["--check"]))
    c.append(("--check missing file", D, ["--check", os.path.join(d, "no_such.dbc")]))
    c.append(("--check a directory", D, ["--check", os.path.join(d, "a_directory")]))
    c.append(("--check binary junk", D, ["--check", os.path.join(d, "junk.log")]))
    c.append(("--output into a directory", D, ["--output", os.path.join(d, "a_directory")]))
    c.append(("--output in a missing directory", D, ["--output", os.path.join(d, "no/such/x.dbc")]))
    c.append(("empty argument", D, [""]))
    c.append(("huge argument", D, [HUGE]))
    c += mc_cases(d)
    return c


MC_GOOD = """[campaign]
name = "cli"
runs = 4
seed = 1
from_deg = -82.82
to_deg = -14.08
hours = 0.01
"""


def mc_cases(d):
    """tether-mc: malformed campaigns, shard specs and options (each must be one line, exit 2;
    tests/mc/mc_cli_test.cpp checks the exit status 2 itself)."""
    files = {
        "good": "",
        "unknown_param": '[[dispersion]]\nkey = "tether.bogus_m"\ndist = "normal"\nrel_sigma = 0.1\n',
        "outside_range": '[[dispersion]]\nkey = "tether.length_m"\ndist = "uniform"\nlo = -10\nhi = 6000\n',
        "normal_leaves_range": '[[dispersion]]\nkey = "tether.lc_fraction"\ndist = "normal"\nsigma = 0.2\n',
        "bad_dist": '[[dispersion]]\nkey = "tether.length_m"\ndist = "cauchy"\nrel_sigma = 0.1\n',
        "neg_sigma": '[[dispersion]]\nkey = "tether.length_m"\ndist = "normal"\nsigma = -1\n',
        "seed_dispersed": '[[dispersion]]\nkey = "sensor.seed"\ndist = "uniform"\nlo = 1\nhi = 9\n',
        "bad_fault": '[[fault]]\nkind = "sensor.melted"\n',
        "fault_prob": '[[fault]]\nkind = "sensor.dropout"\nprobability = 2\n',
        "toplevel_key": 'stray = 1\n',
        "params_unknown": '[params.tether]\nbogus_m = 1\n',
        "params_range": '[params.tether]\nlength_m = -5\n',
        "dispersion_not_table": 'dispersion = 3\n',
        "unknown_section": '[nosuch]\nx = 1\n',
        "law_unknown": '[params.controller]\nlaw = 2\n',
        "law_as_name": '[params.controller]\nlaw = "mintime"\n',
    }
    paths = {}
    for name, extra in files.items():
        paths[name] = os.path.join(d, f"mc_{name}.toml")
        with open(paths[name], "w") as f:
            # a table header goes after [campaign]; a bare key before it (top level)
            f.write(MC_GOOD + extra if extra.startswith("[") else extra + MC_GOOD)
    crit = os.path.join(d, "mc_criterion.toml")
    with open(crit, "w") as f:
        f.write(MC_GOOD.replace('hours = 0.01', 'hours = 0.01\ncriteria = ["ok_fraction >> 2"]'))
    nocamp = os.path.join(d, "mc_nocampaign.toml")
    with open(nocamp, "w") as f:
        f.write("[params.tether]\nlength_m = 5000\n")
    unk = os.path.join(d, "mc_unknown_key.toml")
    with open(unk, "w") as f:
        f.write(MC_GOOD + "bogus = 1\n")
    out = os.path.join(d, "mc_out")
    M = "tether-mc"
    G = paths["good"]
    c = [
        ("no subcommand", M, []),
        ("unknown subcommand", M, ["fly"]),
        ("run without --out", M, ["run", G]),
        ("run without campaign", M, ["run", "--out", out]),
        ("run missing file", M, ["run", os.path.join(d, "no_such.toml"), "--out", out]),
        ("run a directory", M, ["run", os.path.join(d, "a_directory"), "--out", out]),
        ("run bad TOML", M, ["run", os.path.join(d, "syntax.toml"), "--out", out]),
        ("run binary junk", M, ["run", os.path.join(d, "junk.toml"), "--out", out]),
        ("run huge value", M, ["run", os.path.join(d, "huge.toml"), "--out", out]),
        ("run no [campaign]", M, ["run", nocamp, "--out", out]),
        ("run unknown campaign key", M, ["run", unk, "--out", out]),
        ("run malformed criterion", M, ["run", crit, "--out", out]),
    ]
    for name in files:
        if name != "good":
            c.append((f"run campaign {name}", M, ["run", paths[name], "--out", out]))
    for spec in ("5/4", "4/4", "1/0", "a/b", "1", "-1/4", "", "1/4/2", "99999999999999999999/4"):
        c.append((f"run --shard {spec!r}", M, ["run", G, "--shard", spec, "--out", out]))
    c.append(("run more shards than runs", M, ["run", G, "--shard", "0/5", "--out", out]))
    for opt, vals in (("--only", ("4", "-1", "x", "nan", "1e3", HUGE, "")), ("--runs", ("0", "-3", "1.5", "inf", "")),
                      ("--threads", ("0", "-1", "two", "2000", "")), ("--rig", ("-1", "x", "1001", ""))):
        for v in vals:
            c.append((f"run {opt} {v[:12]!r}", M, ["run", G, opt, v, "--out", out]))
    c.append(("run --only with --shard", M, ["run", G, "--only", "1", "--shard", "0/2", "--out", out]))
    c.append(("run unknown option", M, ["run", G, "--out", out, "--no-such-option"]))
    c.append(("merge nothing", M, ["merge"]))
    c.append(("merge missing folder", M, ["merge", os.path.join(d, "no_such_dir")]))
    c.append(("merge not an output folder", M, ["merge", os.path.join(d, "a_directory")]))
    return c


GOOD = [
    ("tether-sim", ["--help"]), ("tether-sim", ["maneuver", "--help"]),
    ("tether-plant", ["--help"]), ("tether-fw", ["--help"]), ("tether-cmd", ["--help"]),
    ("tether-cmd", ["target", "--help"]), ("tether-gw", ["--help"]), ("tether-canutil", ["--help"]),
    ("tether-canutil", ["send", "--help"]), ("tether-fault", ["--help"]),
    ("tether_dbc_gen", ["--help"]), ("tether_dbc_gen", ["--markdown"]),
    ("tether-mc", ["--help"]), ("tether-mc", ["run", "--help"]), ("tether-mc", ["merge", "--help"]),
]


def show(prog, args):
    def short(a):
        return a if len(a) <= 40 else a[:20] + f"...<{len(a)} chars>"
    return " ".join(shlex.quote(short(a)) for a in [prog] + args)


def run(path, args, cwd):
    env = dict(os.environ)
    env.setdefault("ASAN_OPTIONS", "detect_leaks=1")
    t0 = time.monotonic()
    p = subprocess.Popen([path] + args, cwd=cwd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, start_new_session=True, env=env)
    try:
        out, err = p.communicate(timeout=CASE_TIMEOUT_S)
        hung = False
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        out, err = p.communicate()
        hung = True
    return p.returncode, out.decode("utf-8", "replace"), err.decode("utf-8", "replace"), hung, time.monotonic() - t0


def judge_bad(prog, rc, out, err, hung, cores):
    if hung:
        return f"no exit within {CASE_TIMEOUT_S:.0f} s (killed): accepted the input and ran on?"
    if rc < 0:
        return f"killed by signal {-rc} ({signal.Signals(-rc).name})"
    if cores:
        return f"core file left: {cores}"
    for m in CRASH_MARKERS:
        if m in err:
            line = next((ln for ln in err.splitlines() if m in ln), m)
            return f"crash/uncaught error on stderr: {line.strip()[:160]}"
    if rc == 0:
        return "exit 0 (accepted the malformed input)" + (f"; stdout: {out.strip().splitlines()[0][:100]!r}" if out.strip() else "")
    lines = [ln for ln in err.splitlines() if ln.strip()]
    if not lines:
        return f"exit {rc} with nothing on stderr"
    if len(lines) > 1 and prog not in lines[0]:
        return f"exit {rc}, {len(lines)}-line stderr whose first line does not name the program: {lines[0][:120]!r}"
    return None


def main():
    bins = {}
    argv = sys.argv[1:]
    while argv:
        if argv[0] != "--bin" or len(argv) < 2 or "=" not in argv[1]:
            print(f"usage: {sys.argv[0]} --bin NAME=PATH ...", file=sys.stderr)
            return 2
        name, path = argv[1].split("=", 1)
        bins[name] = path
        argv = argv[2:]
    failures = []
    for name, path in bins.items():
        if path == "MISSING" or not os.access(path, os.X_OK):
            failures.append(f"{name}: binary not built ({path}): its cases cannot run")
    with tempfile.TemporaryDirectory(prefix="tether-cli-") as d:
        write_fixtures(d)
        cases = [c for c in build_cases(d) if c[1] in bins and bins[c[1]] != "MISSING"]
        missing_progs = {c[1] for c in build_cases(d)} - set(bins)
        for m in sorted(missing_progs):
            failures.append(f"{m}: not passed with --bin")

        def bad(case):
            label, prog, args = case
            wd = tempfile.mkdtemp(dir=d, prefix="run-")
            rc, out, err, hung, dt = run(bins[prog], args, wd)
            cores = [f for f in os.listdir(wd) if f.startswith("core")]
            why = judge_bad(prog, rc, out, err, hung, cores)
            first = next((ln for ln in err.splitlines() if ln.strip()), "")
            return label, prog, args, why, rc, first, dt

        def good(case):
            prog, args = case
            rc, out, err, hung, dt = run(bins[prog], args, d)
            why = None
            if hung:
                why = "hung"
            elif rc != 0:
                why = f"exit {rc} (expected 0); stderr: {err.strip().splitlines()[0][:120] if err.strip() else ''!r}"
            elif not out.strip():
                why = "exit 0 but nothing on stdout"
            return f"good: {' '.join(args)}", prog, args, why, rc, "", dt

        t0 = time.monotonic()
        with concurrent.futures.ThreadPoolExecutor(max_workers=WORKERS) as ex:
            results = list(ex.map(bad, cases))
            results += list(ex.map(good, [g for g in GOOD if g[0] in bins and bins[g[0]] != "MISSING"]))
        elapsed = time.monotonic() - t0
        slowest = max(results, key=lambda r: r[6]) if results else None
        for label, prog, args, why, rc, first, dt in results:
            if why is not None:
                failures.append(f"{prog} [{label}]: {why}\n    command: {show(prog, args)}")
        ok = len(results) - sum(1 for r in results if r[3] is not None)
        print(f"{len(results)} cases over {len(bins)} programs in {elapsed:.1f} s "
              f"({ok} as expected); slowest {slowest[6]:.2f} s: {show(slowest[1], slowest[2])}"
              if slowest else "no cases")
        if os.environ.get("TETHER_CLI_VERBOSE"):
            for label, prog, args, why, rc, first, dt in results:
                print(f"  {prog} [{label}] rc={rc} {first[:100]!r}")
    if failures:
        print(f"{len(failures)} FAILURES:")
        for f in failures:
            print("  " + f)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
