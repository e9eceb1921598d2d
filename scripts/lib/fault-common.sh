# Shared helpers of the fault-injection scripts (scripts/fault-*.sh). Source it; do not run it.
#
# Every fault script:
#  - prints what it did ("fault-X: <what>") and how to undo it ("fault-X: undo: <command>");
#  - prints, once its fault is in effect, ONE machine-readable line on stdout: a JSON object
#    (fault_report) with the keys
#      "fault"        the script's fault: drop, dup, delay, reorder, flip, partition, busdown,
#                     flood, spoof, replay, freeze, kill, restart, sensor, actuator
#      "kind"         the fault's variant where the script has several (sensor: stuck, hold, ...;
#                     actuator: res-stuck, res-open; flip: gateway, cangw), else null
#      "target"       what it acts on (frame id, bus, gateway link, pid), as text
#      "sim_time_s"   the simulation time at which the fault took effect (number), or null when
#                     the script cannot know it
#      "time_source"  where sim_time_s comes from: "first_frame" (tether-canutil spoof, replay,
#                     flood: the newest valid SensorTime before the first injected frame),
#                     "gateway" (the simulation clock of the tether-gw given with --gw, read
#                     right after the fault was applied), or null
#      "undo"         the command that undoes the fault ("; " between several), or null when
#                     nothing is left to undo (spoof, replay) or the script undoes it itself
#                     (flood: the flooder is stopped at the end of --duration-s or on Ctrl-C)
#    scripts/fault-campaign.sh (scripts/rig/faultline.py) takes the injection time from it;
#    every other output line is text for people;
#  - undoes its fault on exit: at the end of --duration-s S (wall seconds), on Ctrl-C/SIGTERM,
#    or on any error after the fault was applied (traps on EXIT, INT, TERM);
#  - with --duration-s 0 (the default for lasting faults) holds the fault until Ctrl-C;
#  - exits 2 with a one-line message on bad arguments, 1 when the fault could not be applied.
# Binaries are found in $TETHER_BIN_DIR, else the first of build/, build-faults/ that has them.

FAULT_ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
FAULT_NAME=${FAULT_NAME:-$(basename "$0" .sh)}
FAULT_UNDO=()
FAULT_UNDONE=0
FAULT_REPORTED=0

fault_say() { printf '%s: %s\n' "$FAULT_NAME" "$*"; }
fault_die() { printf '%s: %s\n' "$FAULT_NAME" "$1" >&2; exit "${2:-2}"; }
fault_usage_die() { printf '%s: %s (see --help)\n' "$FAULT_NAME" "$1" >&2; exit 2; }
# fault_need_value "$@" at the top of an argument loop: an option (--x) given as the last
# argument, without its value, is a usage error (exit 2, one line) rather than bash's
# "unbound variable". --cangw takes two values.
fault_need_value() {
  case $1 in
    -h|--help) ;;
    --cangw) (($# >= 3)) || fault_usage_die "$1 needs two values (SRC DST)" ;;
    --*) (($# >= 2)) || fault_usage_die "$1 needs a value" ;;
  esac
}

# fault_bin NAME -> path of a project binary (tether-gw, tether-canutil, tether-fault, ...)
fault_bin() {
  local name=$1 d
  local dirs=()
  [[ -n ${TETHER_BIN_DIR:-} ]] && dirs+=("$TETHER_BIN_DIR")
  dirs+=("$FAULT_ROOT/build" "$FAULT_ROOT/build-faults")
  for d in "${dirs[@]}"; do
    for sub in "" can/gw plant firmware sim; do
      if [[ -x $d/$sub/$name ]]; then printf '%s\n' "$d/$sub/$name"; return 0; fi
    done
  done
  fault_die "cannot find $name (build it: cmake --build build --target $name, or set TETHER_BIN_DIR)" 1
}

# Undo actions, run once, newest first.
fault_run_undo() {
  ((FAULT_UNDONE)) && return 0
  FAULT_UNDONE=1
  local i
  for ((i = ${#FAULT_UNDO[@]} - 1; i >= 0; i--)); do
    fault_say "undoing: ${FAULT_UNDO[i]}"
    eval "${FAULT_UNDO[i]}" || fault_say "undo failed: ${FAULT_UNDO[i]}"
  done
}
# fault_on_undo "shell command": registered and announced.
fault_on_undo() {
  FAULT_UNDO+=("$1")
  fault_say "undo: $1"
}
trap 'fault_run_undo' EXIT
trap 'fault_say "interrupted"; exit 130' INT
trap 'fault_say "terminated"; exit 143' TERM

# fault_hold SECONDS: keep the fault for SECONDS of wall time (0: until Ctrl-C).
fault_hold() {
  local s=$1
  if [[ $s == 0 || $s == 0.0 ]]; then
    fault_say "holding the fault; Ctrl-C undoes it"
    while :; do sleep 1; done
  else
    fault_say "holding the fault for $s s (wall)"
    sleep "$s"
  fi
}

fault_is_number() { [[ $1 =~ ^[0-9]+([.][0-9]+)?$ ]]; }
fault_is_hexid() { [[ $1 =~ ^(0x)?[0-9A-Fa-f]{1,8}$ ]]; }
# vcan0/can0/other interface names are SocketCAN; unix:/mem: are the project's buses.
fault_is_socketcan() { [[ $1 != unix:* && $1 != mem:* ]]; }

# fault_help: prints the script's leading comment block (line 2 up to the first non-comment line).
fault_help() { awk 'NR == 1 { next } /^#/ { print; next } { exit }' "$0"; }

# fault_parse_rule_args "OPT=VAR ..." "$@": the argument loop of the gateway-rule scripts
# (fault-drop, -dup, -delay, -reorder). --gw SOCKET sets FAULT_GW_SOCK; each listed OPT takes
# one value into the caller's variable VAR (the last one given wins); -h/--help prints
# fault_help and exits 0; anything else exits 2 with one line. Then the variable of --id must
# hold a hex identifier (exit 2 otherwise). Checks of the other values stay with the caller.
fault_parse_rule_args() {
  local _spec=$1 _pair _hit _idvar=""
  shift
  for _pair in $_spec; do
    if [[ ${_pair%%=*} == --id ]]; then _idvar=${_pair#*=}; fi
  done
  while (($#)); do
    fault_need_value "$@"
    case $1 in
      --gw) FAULT_GW_SOCK=$2; shift 2; continue ;;
      -h|--help) fault_help; exit 0 ;;
    esac
    _hit=""
    for _pair in $_spec; do
      if [[ $1 == "${_pair%%=*}" ]]; then _hit=${_pair#*=}; break; fi
    done
    [[ -n $_hit ]] || fault_usage_die "unknown argument '$1'"
    printf -v "$_hit" '%s' "$2"
    shift 2
  done
  fault_is_hexid "${!_idvar}" || fault_usage_die "--id ID (hex) is required"
}

# fault_gw CMD...: one command to a running tether-gw (see docs/faults.md), reply printed.
fault_gw() {
  [[ -n ${FAULT_GW_SOCK:-} ]] || fault_usage_die "--gw SOCKET (tether-gw --control SOCKET) is required"
  local out
  if ! out=$("$(fault_bin tether-gw)" ctl "$FAULT_GW_SOCK" "$@" 2>&1); then
    fault_die "gateway: $out" 1
  fi
  printf '%s\n' "$out"
}

# Adds a gateway rule and registers its removal.
fault_gw_rule() {
  local reply handle
  reply=$(fault_gw add "$@") || exit 1
  handle=${reply#ok handle=}
  fault_say "gateway rule #$handle: $*"
  fault_on_undo "'$(fault_bin tether-gw)' ctl '$FAULT_GW_SOCK' del $handle >/dev/null"
}

# fault_pid_start_s PID -> the process's start time, seconds since the epoch (to the clock tick;
# the kernel's boot time is whole seconds), or nothing when it is gone.
fault_pid_start_s() {
  local stat rest ticks btime hz
  stat=$(cat "/proc/$1/stat" 2>/dev/null) || return 1
  rest=${stat##*) }   # after the command name, which may hold spaces and parentheses
  ticks=$(awk '{ print $20 }' <<<"$rest")
  btime=$(awk '$1 == "btime" { print $2 }' /proc/stat)
  hz=$(getconf CLK_TCK)
  awk -v b="$btime" -v t="$ticks" -v h="$hz" 'BEGIN { printf "%.3f\n", b + t / h }'
}

# fault_pid (--pid P | --pid-file F) [EXPECT] -> the pid, checked alive. From a pid file it must
# also be the process the file was written for: a process that started after the file was
# last written (more than the 1 s the start time can be off) is an unrelated process that
# reused a stale pid, and is refused (exit 1). EXPECT (e.g. tether-plant), when given, must
# occur in the process's command line (/proc/PID/cmdline).
fault_pid() {
  local pid=$1 file=$2 expect=${3:-}
  if [[ -z $pid && -n $file ]]; then
    [[ -r $file ]] || fault_die "cannot read pid file $file" 1
    pid=$(tr -dc 0-9 <"$file")
  fi
  [[ -n $pid ]] || fault_usage_die "give --pid PID or --pid-file FILE"
  kill -0 "$pid" 2>/dev/null || fault_die "process $pid is not running" 1
  if [[ -n $file ]]; then
    local started written
    started=$(fault_pid_start_s "$pid") || fault_die "process $pid is not running" 1
    written=$(date -r "$file" +%s.%N)
    if awk -v s="$started" -v w="$written" 'BEGIN { exit !(s > w + 1) }'; then
      fault_die "pid file $file is stale: process $pid started after the file was written (a reused pid): not signalling it" 1
    fi
  fi
  if [[ -n $expect ]]; then
    local cmdline
    cmdline=$(tr '\0' ' ' <"/proc/$pid/cmdline" 2>/dev/null) || fault_die "process $pid is not running" 1
    [[ $cmdline == *"$expect"* ]] ||
      fault_die "process $pid is not $expect (its command line: ${cmdline:0:80}): not signalling it" 1
  fi
  printf '%s\n' "$pid"
}

# fault_json KEY=TEXT... KEY:=JSON...: one JSON object on stdout (TEXT as a JSON string; JSON,
# e.g. a number or null, as it is).
fault_json() {
  python3 -c '
import json, sys
rec = {}
for a in sys.argv[1:]:
    k, _, v = a.partition("=")
    if k.endswith(":"):
        rec[k[:-1]] = json.loads(v)
    else:
        rec[k] = v
print(json.dumps(rec), flush=True)' "$@"
}

# fault_gw_sim_time: the simulation time of the gateway given with --gw (its "stats" reply), or
# "null" without a gateway or when it does not answer.
fault_gw_sim_time() {
  local out
  if [[ -n ${FAULT_GW_SOCK:-} ]] && out=$("$(fault_bin tether-gw)" ctl "$FAULT_GW_SOCK" stats 2>/dev/null) &&
     [[ " $out " =~ \ sim_t=([0-9]+([.][0-9]+)?)\  ]]; then
    printf '%s\n' "${BASH_REMATCH[1]}"
  else
    printf 'null\n'
  fi
}

# fault_report FAULT KIND TARGET [SIM_TIME_S SOURCE]: prints the script's JSON line (see the
# header), once. KIND "" is null. Without SIM_TIME_S the gateway's clock is read (null without
# --gw); SIM_TIME_S "null" says the time is unknown.
fault_report() {
  ((FAULT_REPORTED)) && return 0
  FAULT_REPORTED=1
  local fault=$1 kind=$2 target=$3 t=${4:-} src=${5:-}
  if [[ -z $t ]]; then
    t=$(fault_gw_sim_time)
    src=gateway
  fi
  [[ $t =~ ^[0-9]+([.][0-9]+)?([eE][+-]?[0-9]+)?$ ]] || { t=null; src=""; }
  local args=(fault="$fault")
  if [[ -n $kind ]]; then args+=(kind="$kind"); else args+=("kind:=null"); fi
  args+=(target="$target" "sim_time_s:=$t")
  if [[ -n $src ]]; then args+=(time_source="$src"); else args+=("time_source:=null"); fi
  if ((${#FAULT_UNDO[@]})); then
    local undo="" u
    for u in "${FAULT_UNDO[@]}"; do undo+=${undo:+; }$u; done
    args+=(undo="$undo")
  else
    args+=("undo:=null")
  fi
  fault_json "${args[@]}"
}

# fault_tool_json_to_stderr: passes a tool's output (stdin) to stdout, except its own JSON lines,
# which go to stderr (the script's stdout holds one JSON line, its own).
fault_tool_json_to_stderr() {
  local line
  while IFS= read -r line; do
    if [[ $line == "{"* ]]; then printf '%s\n' "$line" >&2; else printf '%s\n' "$line"; fi
  done
}

# fault_relay_injector FAULT TARGET: passes tether-canutil's output (stdin) through to stdout
# and prints the JSON line (fault_report) when the injector says at which simulation time its
# first frame went out: its text line "first frame sent at sim_t=T s" (T "unknown": null), or
# a JSON line of its own with "first_frame_sim_time_s" (sent to stderr, so that stdout holds one
# JSON line). Without either, the JSON line (sim_time_s null) comes at the end of its output.
fault_relay_injector() {
  local fault=$1 target=$2 line
  while IFS= read -r line; do
    if [[ $line == "{"* ]]; then
      printf '%s\n' "$line" >&2
      if [[ $line =~ \"first_frame_sim_time_s\":[[:space:]]*([0-9.eE+-]+|null) ]]; then
        fault_report "$fault" "" "$target" "${BASH_REMATCH[1]}" first_frame
      fi
      continue
    fi
    printf '%s\n' "$line"
    if [[ $line =~ first\ frame\ sent\ at\ sim_t=([0-9]+([.][0-9]+)?)\ s ]]; then
      fault_report "$fault" "" "$target" "${BASH_REMATCH[1]}" first_frame
    elif [[ $line == *"first frame sent at sim_t=unknown"* ]]; then
      fault_report "$fault" "" "$target" null
    fi
  done
  fault_report "$fault" "" "$target" null
}
