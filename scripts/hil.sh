#!/usr/bin/env bash
# scripts/hil.sh -- the rig's main job: the plant emulator (tether-plant) and the flight
# controller (tether-fw) as two processes over CAN, running the paper's Fig. 6 maneuver
# (-82.82 -> -14.08 deg, zeta = 1, wn = 1.7e-4 rad/s, 25 h of simulation time).
#
#   scripts/hil.sh [--from DEG] [--to DEG] [--wn RAD_S] [--zeta Z] [--hours H]
#                  [--lockstep | --time-scale S] [--period-s P] [--bus SPEC] [--json]
#                  [--build-dir DIR] [--no-setup] [--no-plot] [--law eq13|mintime]
#                  [--set SECTION.KEY=VALUE]...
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
# --set (repeatable) goes to both processes: truth keys (orbit.*, tether.*, field.*) move the
# plant, model.* keys the controller; the summary names the model/truth mismatch and the truth
# plant's effects.
# --law mintime: the controller tracks a minimum-time plan (common/plan.hpp) instead of Eq. 13.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD

FROM=-82.82 TO=-14.08 WN=1.7e-4 ZETA=1 HOURS=25
LAW=eq13 LOCKSTEP=0 TIME_SCALE=1800 TIME_SCALE_GIVEN=0 BUS="" JSON=0 SETUP=1 PLOT=1 PERIOD=""
BUILD_DIR=${TETHER_BUILD_DIR:-build}
EXTRA_SET=()

usage() { sed -n '2,26p' "$0" | sed 's/^# \{0,1\}//'; }
die() { echo "hil: error: $*" >&2; exit 2; }
is_number() { [[ $1 =~ ^[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?$ ]]; }
need_value() { [[ $# -ge 2 && -n $2 ]] || die "$1 needs a value"; }

while [[ $# -gt 0 ]]; do
  case $1 in
    --from) need_value "$@"; FROM=$2; shift 2 ;;
    --to) need_value "$@"; TO=$2; shift 2 ;;
    --wn) need_value "$@"; WN=$2; shift 2 ;;
    --zeta) need_value "$@"; ZETA=$2; shift 2 ;;
    --law) need_value "$@"; LAW=$2; shift 2 ;;
    --hours) need_value "$@"; HOURS=$2; shift 2 ;;
    --time-scale) need_value "$@"; TIME_SCALE=$2; TIME_SCALE_GIVEN=1; shift 2 ;;
    --lockstep) LOCKSTEP=1; shift ;;
    --period-s) need_value "$@"; PERIOD=$2; shift 2 ;;
    --bus) need_value "$@"; BUS=$2; shift 2 ;;
    --json) JSON=1; shift ;;
    --build-dir) need_value "$@"; BUILD_DIR=$2; shift 2 ;;
    --no-setup) SETUP=0; shift ;;
    --no-plot) PLOT=0; shift ;;
    --set) need_value "$@"; [[ $2 == *=* ]] || die "--set '$2' is not SECTION.KEY=VALUE"; EXTRA_SET+=(--set "$2"); shift 2 ;;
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
[[ $LAW == eq13 || $LAW == mintime ]] || die "--law '$LAW': one of eq13, mintime"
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
PERIOD_SET=(--set "controller.period_s=$PERIOD" --set "sensor.period_s=$PERIOD" ${EXTRA_SET[@]+"${EXTRA_SET[@]}"})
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

say "hil: maneuver $FROM -> $TO deg, law $LAW, zeta $ZETA, wn $WN rad/s, $HOURS h simulated, $TIMING_TEXT, period $PERIOD s"
say "hil: output in $OUT"
started=$(date +%s.%N)
# fd 3: where progress lines go (stdout, or stderr with --json so that stdout stays JSON)
if [[ $JSON == 1 ]]; then exec 3>&2; else exec 3>&1; fi
"$PLANT" --bus "$BUS" "${TIMING[@]}" --from "$FROM" --duration-s "$DURATION" \
  --csv "$OUT/plant.csv" --bus-log "$OUT/bus.log" --json-summary "$OUT/plant.json" \
  "${PERIOD_SET[@]}" --progress-s 2 --log-level warn >"$OUT/plant.out" 2> >(tee "$OUT/plant.err" | grep --line-buffered '^\[plant\] t=' | sed -u 's/^\[plant\] /  /' >&3) &
PLANT_PID=$!
"$FW" --bus "$BUS" "${TIMING[@]}" --target "$TO" --wn "$WN" --zeta "$ZETA" --law "$LAW" --mode maneuver \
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

# ---- summary and plot (scripts/rig/hil.py: settle time and Res_u range from the plant's JSON) --
summary_args=(--out "$OUT" --bus "$BUS" --from "$FROM" --to "$TO" --wn "$WN" --zeta "$ZETA" --law "$LAW" --wall-s "$wall_s")
if [[ $LOCKSTEP == 1 ]]; then summary_args+=(--lockstep); else summary_args+=(--time-scale "$TIME_SCALE"); fi
[[ $PLOT == 1 ]] && summary_args+=(--plot)
[[ $JSON == 1 ]] && summary_args+=(--json)
PYTHONPATH="$ROOT/scripts" /usr/bin/python3 -m rig.hil "${summary_args[@]}" || { echo "hil: error: summary failed" >&2; exit 1; }
[[ $rc_plant == 0 && $rc_fw == 0 ]] || exit 1
