#!/usr/bin/env bash
# scripts/hil.sh -- the rig's main job: the plant emulator (tether-plant) and the flight
# controller (tether-fw) as two processes over CAN, running the paper's Fig. 6 maneuver
# (-82.82 -> -14.08 deg, zeta = 1, wn = 1.7e-4 rad/s, 25 h of simulation time).
#
#   scripts/hil.sh [--from DEG] [--to DEG] [--wn RAD_S] [--zeta Z] [--hours H]
#                  [--lockstep | --time-scale S] [--period-s P] [--bus SPEC] [--json]
#                  [--build-dir DIR] [--no-setup] [--no-plot]
#
# Steps: scripts/setup.sh (apt packages, idempotent); builds tether-plant tether-fw tether-cmd
# tether-sim in build/ when one is missing; picks the bus (vcan0 if present or creatable with
# scripts/setup-vcan.sh, otherwise the AF_UNIX bus unix:hil-<pid>, and says so; --bus chooses);
# starts both processes, shows progress (simulation time, theta2, Res_u, controller mode) every
# 2 s; ends with a summary (settle time, final error, Res_u range, cycle slips) and the paths of
# the telemetry CSVs, the bus log and a PNG plot under out/hil-<timestamp>/.
# Real time by default at --time-scale 1800 (25 h in 50 s of wall time) with a control and
# sensor period of --period-s 10 s of simulation time (a 180 Hz loop; the plant integrates at
# plant.step_s = 1 s inside); hours-long dynamics need no more, and a 1.8 kHz loop (period 1 s)
# on a loaded 2-core host misses samples. --lockstep runs as fast as the two processes can
# exchange frames (period 1 s unless --period-s), deterministically. With --json the last line
# of output is one JSON object. Both processes are stopped on every exit path (trap).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD

FROM=-82.82 TO=-14.08 WN=1.7e-4 ZETA=1 HOURS=25
LOCKSTEP=0 TIME_SCALE=1800 TIME_SCALE_GIVEN=0 BUS="" JSON=0 SETUP=1 PLOT=1 PERIOD=""
BUILD_DIR=${TETHER_BUILD_DIR:-build}

usage() { sed -n '2,19p' "$0" | sed 's/^# \{0,1\}//'; }
die() { echo "hil: error: $*" >&2; exit 2; }
is_number() { [[ $1 =~ ^[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?$ ]]; }
need_value() { [[ $# -ge 2 && -n $2 ]] || die "$1 needs a value"; }

while [[ $# -gt 0 ]]; do
  case $1 in
    --from) need_value "$@"; FROM=$2; shift 2 ;;
    --to) need_value "$@"; TO=$2; shift 2 ;;
    --wn) need_value "$@"; WN=$2; shift 2 ;;
    --zeta) need_value "$@"; ZETA=$2; shift 2 ;;
    --hours) need_value "$@"; HOURS=$2; shift 2 ;;
    --time-scale) need_value "$@"; TIME_SCALE=$2; TIME_SCALE_GIVEN=1; shift 2 ;;
    --lockstep) LOCKSTEP=1; shift ;;
    --period-s) need_value "$@"; PERIOD=$2; shift 2 ;;
    --bus) need_value "$@"; BUS=$2; shift 2 ;;
    --json) JSON=1; shift ;;
    --build-dir) need_value "$@"; BUILD_DIR=$2; shift 2 ;;
    --no-setup) SETUP=0; shift ;;
    --no-plot) PLOT=0; shift ;;
    -h|--help) usage; exit 0 ;;
    *) die "unknown option '$1' (see --help)" ;;
  esac
done
if [[ -z $PERIOD ]]; then
  if [[ $LOCKSTEP == 1 ]]; then PERIOD=1; else PERIOD=10; fi
fi
for v in FROM TO WN ZETA HOURS TIME_SCALE PERIOD; do
  is_number "${!v}" || die "--$(echo "$v" | tr 'A-Z_' 'a-z-') '${!v}' is not a number"
done
awk -v h="$HOURS" 'BEGIN{exit !(h > 0 && h <= 1000)}' || die "--hours must be in (0, 1000]"
awk -v s="$TIME_SCALE" 'BEGIN{exit !(s > 0 && s <= 1e7)}' || die "--time-scale must be in (0, 1e7]"
awk -v p="$PERIOD" 'BEGIN{exit !(p >= 0.01 && p <= 600)}' || die "--period-s must be in [0.01, 600]"
[[ $LOCKSTEP == 1 && $TIME_SCALE_GIVEN == 1 ]] && die "--lockstep and --time-scale exclude each other"

say() { if [[ $JSON == 1 ]]; then echo "$*" >&2; else echo "$*"; fi; }

# ---- setup and build --------------------------------------------------------------------
if [[ $SETUP == 1 ]]; then
  scripts/setup.sh >&2
fi
TARGETS=(tether-plant tether-fw tether-cmd tether-sim)
find_bin() {  # binaries live in <build>/<area>/<name>
  local t=$1
  find "$BUILD_DIR" -maxdepth 3 -type f -name "$t" -perm -u+x 2>/dev/null | head -1
}
missing=()
for t in "${TARGETS[@]}"; do [[ -n $(find_bin "$t") ]] || missing+=("$t"); done
if ((${#missing[@]} > 0)); then
  say "hil: building ${missing[*]} in $BUILD_DIR/"
  if [[ ! -f $BUILD_DIR/build.ninja && ! -f $BUILD_DIR/Makefile ]]; then
    cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release >&2
  fi
  cmake --build "$BUILD_DIR" --target "${TARGETS[@]}" -j"$(nproc)" >&2
fi
PLANT=$(find_bin tether-plant) FW=$(find_bin tether-fw)
[[ -x $PLANT && -x $FW ]] || die "tether-plant / tether-fw not found in $BUILD_DIR after the build"

# ---- bus --------------------------------------------------------------------------------
if [[ -z $BUS ]]; then
  if ip link show vcan0 >/dev/null 2>&1; then
    BUS=vcan0
    say "hil: bus vcan0 (present)"
  elif [[ -x scripts/setup-vcan.sh ]] && scripts/setup-vcan.sh >/dev/null 2>&1 && ip link show vcan0 >/dev/null 2>&1; then
    BUS=vcan0
    say "hil: bus vcan0 (created by scripts/setup-vcan.sh)"
  else
    BUS=unix:hil-$$
    say "hil: no vcan0 here (this kernel has no SocketCAN, or it cannot be created): using the AF_UNIX bus $BUS"
  fi
else
  say "hil: bus $BUS (--bus)"
fi
if [[ $BUS == unix:* ]]; then
  # shellcheck source=lib/unix-qlen.sh
  source "$ROOT/scripts/lib/unix-qlen.sh"
  raise_unix_qlen 512
fi

# ---- run --------------------------------------------------------------------------------
OUT=$ROOT/out/hil-$(date +%Y%m%d-%H%M%S)-$$
mkdir -p "$OUT"
PERIOD_SET=(--set "controller.period_s=$PERIOD" --set "sensor.period_s=$PERIOD")
DURATION=$(awk -v h="$HOURS" 'BEGIN{printf "%.3f", h * 3600}')
if [[ $LOCKSTEP == 1 ]]; then
  TIMING=(--lockstep)
  TIMING_TEXT="lockstep (as fast as possible)"
  WALL_LIMIT=$(awk -v d="$DURATION" 'BEGIN{printf "%d", 120 + d / 500}')
else
  TIMING=(--time-scale "$TIME_SCALE")
  TIMING_TEXT="real time x$TIME_SCALE"
  WALL_LIMIT=$(awk -v d="$DURATION" -v s="$TIME_SCALE" 'BEGIN{printf "%d", 60 + 2 * d / s}')
fi

PLANT_PID="" FW_PID=""
stop_all() {
  local pid
  for pid in $FW_PID $PLANT_PID; do kill -TERM "$pid" 2>/dev/null || true; done
  for _ in $(seq 30); do
    local alive=0
    for pid in $FW_PID $PLANT_PID; do kill -0 "$pid" 2>/dev/null && alive=1; done
    [[ $alive == 0 ]] && break
    sleep 0.1
  done
  for pid in $FW_PID $PLANT_PID; do kill -KILL "$pid" 2>/dev/null || true; done
}
trap 'stop_all' EXIT
trap 'say "hil: interrupted"; stop_all; exit 130' INT TERM

say "hil: maneuver $FROM -> $TO deg, zeta $ZETA, wn $WN rad/s, $HOURS h simulated, $TIMING_TEXT, period $PERIOD s"
say "hil: output in $OUT"
started=$(date +%s.%N)
# fd 3: where progress lines go (stdout, or stderr with --json so that stdout stays JSON)
if [[ $JSON == 1 ]]; then exec 3>&2; else exec 3>&1; fi
"$PLANT" --bus "$BUS" "${TIMING[@]}" --from "$FROM" --duration-s "$DURATION" \
  --csv "$OUT/plant.csv" --bus-log "$OUT/bus.log" --json-summary "$OUT/plant.json" \
  "${PERIOD_SET[@]}" --progress-s 2 --log-level warn >"$OUT/plant.out" 2> >(tee "$OUT/plant.err" | grep --line-buffered '^\[plant\] t=' | sed -u 's/^\[plant\] /  /' >&3) &
PLANT_PID=$!
"$FW" --bus "$BUS" "${TIMING[@]}" --target "$TO" --wn "$WN" --zeta "$ZETA" --mode maneuver \
  "${PERIOD_SET[@]}" --duration-s "$DURATION" --csv "$OUT/controller.csv" --json-summary "$OUT/controller.json" \
  --log-level warn >"$OUT/controller.out" 2>"$OUT/controller.err" &
FW_PID=$!

rc_plant="" rc_fw=""
deadline=$(( $(date +%s) + WALL_LIMIT ))
while :; do
  if [[ -z $rc_plant ]] && ! kill -0 "$PLANT_PID" 2>/dev/null; then
    wait "$PLANT_PID" && rc_plant=0 || rc_plant=$?
  fi
  if [[ -z $rc_fw ]] && ! kill -0 "$FW_PID" 2>/dev/null; then
    wait "$FW_PID" && rc_fw=0 || rc_fw=$?
  fi
  [[ -n $rc_plant && -n $rc_fw ]] && break
  # one finished: give the other a few seconds to reach the same end, then stop it
  if [[ -n $rc_plant || -n $rc_fw ]]; then
    ((${grace:=50} > 0)) || { say "hil: stopping the remaining process"; stop_all; }
    grace=$((grace - 1))
  fi
  if (( $(date +%s) > deadline )); then
    say "hil: error: no end after ${WALL_LIMIT} s of wall time; stopping both"
    stop_all
  fi
  sleep 0.1
done
wall_s=$(awk -v a="$started" -v b="$(date +%s.%N)" 'BEGIN{printf "%.2f", b - a}')
trap - EXIT INT TERM
sleep 0.3  # let the progress pipe drain

if [[ $rc_plant != 0 || $rc_fw != 0 ]]; then
  echo "hil: error: tether-plant exit $rc_plant, tether-fw exit $rc_fw; logs:" >&2
  tail -n 5 "$OUT/plant.err" "$OUT/controller.err" >&2 || true
fi

# ---- summary and plot -------------------------------------------------------------------
export OUT BUS FROM TO WN ZETA wall_s PLOT JSON LOCKSTEP TIME_SCALE
/usr/bin/python3 - <<'PY' || { echo "hil: error: summary failed" >&2; exit 1; }
import csv, json, math, os, sys
def wrap(d): return (d + 180.0) % 360.0 - 180.0
out = os.environ["OUT"]; to = float(os.environ["TO"])
def load(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))
def num(x):
    try: return float(x)
    except (TypeError, ValueError): return math.nan
def jload(path):
    try:
        with open(path) as f: return json.load(f)
    except Exception: return {}
plant = load(os.path.join(out, "plant.csv"))
ctl_rows = load(os.path.join(out, "controller.csv")) if os.path.exists(os.path.join(out, "controller.csv")) else []
pj, cj = jload(os.path.join(out, "plant.json")), jload(os.path.join(out, "controller.json"))
t = [num(r["t_s"]) for r in plant]
th = [wrap(num(r["theta_deg"])) for r in plant]  # the plant's theta2 is continuous
res = [num(r["res_applied_ohm"]) for r in plant]
opn = [r["open_circuit"] == "1" for r in plant]
def wrap(d): return (d + 180.0) % 360.0 - 180.0
settle = None
last_out = None
for ti, x in zip(t, th):
    if abs(wrap(x - to)) > 0.1: last_out = ti
if t and (last_out is None or last_out < t[-1]):
    settle = (last_out or 0.0) / 3600.0
# Res_u range while the controller commands (after its first setpoint: plant rows once the
# controller reported a mode other than NONE/INIT)
act = [r for r, o, row in zip(res, opn, plant) if not o and row.get("ctl_mode") not in ("NONE", "INIT", "STANDBY")]
if not act: act = [r for r, o in zip(res, opn) if not o]
slips = cj.get("cycle_slips", pj.get("cycle_slips"))
summary = {
    "settle_time_h": settle, "settled": settle is not None,
    "final_theta_deg": th[-1] if th else None,
    "final_error_deg": wrap(th[-1] - to) if th else None,
    "min_res_u_ohm": min(act) if act else None, "max_res_u_ohm": max(act) if act else None,
    "cycle_slips": slips, "bus": os.environ["BUS"], "wall_s": float(os.environ["wall_s"]),
    "mode": "lockstep" if os.environ["LOCKSTEP"] == "1" else "realtime",
    "time_scale": None if os.environ["LOCKSTEP"] == "1" else float(os.environ["TIME_SCALE"]),
    "from_deg": float(os.environ["FROM"]), "to_deg": to,
    "wn_rad_s": float(os.environ["WN"]), "zeta": float(os.environ["ZETA"]),
    "sim_time_h": t[-1] / 3600.0 if t else 0.0, "plant_rows": len(plant), "controller_rows": len(ctl_rows),
    "frames_rejected_by_plant": pj.get("frames_rejected"),
    "samples_skipped": pj.get("samples_skipped"),
    "controller_final_mode": pj.get("controller_mode"),
    "out_dir": out, "plant_csv": os.path.join(out, "plant.csv"),
    "controller_csv": os.path.join(out, "controller.csv"),
    "bus_log": os.path.join(out, "bus.log"), "plot": None,
}
if os.environ["PLOT"] == "1" and t:
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        th_h = [x / 3600.0 for x in t]
        a1.plot(th_h, th, label="theta2 (plant truth)")
        a1.axhline(to, color="gray", ls="--", lw=0.8, label="target")
        a1.set_ylabel("theta2 [deg]"); a1.legend(loc="best"); a1.grid(True, lw=0.3)
        a2.plot(th_h, [r if not o else math.nan for r, o in zip(res, opn)], color="C1", label="Res_u applied")
        a2.set_ylabel("Res_u [Ohm]"); a2.set_xlabel("simulation time [h]"); a2.grid(True, lw=0.3)
        a1.set_title(f"{summary['from_deg']} -> {to} deg, zeta {summary['zeta']}, wn {summary['wn_rad_s']} rad/s, {summary['mode']}, bus {summary['bus']}")
        fig.tight_layout()
        png = os.path.join(out, "maneuver.png")
        fig.savefig(png, dpi=110)
        summary["plot"] = png
    except Exception as e:  # no matplotlib: say so, keep the rest
        print(f"hil: no plot ({e})", file=sys.stderr)
def f(x, spec):
    return "n/a" if x is None else format(x, spec)
lines = [
    "hil: summary",
    f"  settle time (within 0.1 deg of {to} deg): " + (f"{settle:.2f} h" if settle is not None else "not settled"),
    f"  final theta2 {f(summary['final_theta_deg'], '.4f')} deg, error {f(summary['final_error_deg'], '+.4f')} deg after {summary['sim_time_h']:.2f} h",
    f"  Res_u range {f(summary['min_res_u_ohm'], '.1f')} .. {f(summary['max_res_u_ohm'], '.1f')} Ohm",
    f"  cycle slips {slips}, frames rejected by the plant {summary['frames_rejected_by_plant']}, wall time {summary['wall_s']:.1f} s",
    f"  plant CSV      {summary['plant_csv']}",
    f"  controller CSV {summary['controller_csv']}",
    f"  bus log        {summary['bus_log']}",
    f"  plot           {summary['plot'] or 'none'}",
]
stream = sys.stderr if os.environ["JSON"] == "1" else sys.stdout
print("\n".join(lines), file=stream)
if os.environ["JSON"] == "1":
    print(json.dumps(summary))
PY
[[ $rc_plant == 0 && $rc_fw == 0 ]] || exit 1
