# Shared helpers of the fault-injection scripts (scripts/fault-*.sh). Source it; do not run it.
#
# Every fault script:
#  - prints what it did ("fault-X: <what>") and how to undo it ("fault-X: undo: <command>");
#  - undoes its fault on exit: at the end of --duration-s S (wall seconds), on Ctrl-C/SIGTERM,
#    or on any error after the fault was applied (traps on EXIT, INT, TERM);
#  - with --duration-s 0 (the default for lasting faults) holds the fault until Ctrl-C;
#  - exits 2 with a one-line message on bad arguments, 1 when the fault could not be applied.
# Binaries are found in $TETHER_BIN_DIR, else the first of build/, build-faults/ that has them.

FAULT_ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
FAULT_NAME=${FAULT_NAME:-$(basename "$0" .sh)}
FAULT_UNDO=()
FAULT_UNDONE=0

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

# fault_pid (--pid P | --pid-file F) -> the pid, checked alive.
fault_pid() {
  local pid=$1 file=$2
  if [[ -z $pid && -n $file ]]; then
    [[ -r $file ]] || fault_die "cannot read pid file $file" 1
    pid=$(tr -dc 0-9 <"$file")
  fi
  [[ -n $pid ]] || fault_usage_die "give --pid PID or --pid-file FILE"
  kill -0 "$pid" 2>/dev/null || fault_die "process $pid is not running" 1
  printf '%s\n' "$pid"
}
