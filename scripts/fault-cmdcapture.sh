#!/usr/bin/env bash
# Captures an operator command as an attacker listening on the bus would have recorded it: on a
# private bus (unix:cmdcapture-PID), tether-cmd sends the command (signed with --key-file when
# given, as the genuine operator's is) while tether-canutil dump logs OperatorCommand and its
# authenticator (0x200, 0x201) into --log FILE (candump -l). `fault-replay.sh --log FILE`
# replays the capture later (a replayed operator command).
#   scripts/fault-cmdcapture.sh --log FILE [--key-file K] mode safe|hold|standby|maneuver
#   scripts/fault-cmdcapture.sh --log FILE [--key-file K] target DEG
# Exit 1 when nothing was captured. Nothing to undo (the private bus is gone with its members).
set -euo pipefail
source "$(dirname "$0")/lib/fault-common.sh"
log="" key=() cmd=()
while (($#)); do
  case $1 in
    --log) fault_need_value "$@"; log=$2; shift 2 ;;
    --key-file) fault_need_value "$@"; key=(--key-file "$2"); shift 2 ;;
    -h|--help) sed -n '2,10p' "$0"; exit 0 ;;
    mode|target) cmd=("$@"); break ;;
    *) fault_usage_die "unknown argument '$1'" ;;
  esac
done
[[ -n $log ]] || fault_usage_die "--log FILE is required"
((${#cmd[@]} == 2)) || fault_usage_die "a command is required: mode MODE or target DEG"
bus="unix:cmdcapture-$$"
n=1; ((${#key[@]})) && n=2   # the command, and its authenticator when signed
cu=$(fault_bin tether-canutil)
"$cu" dump "$bus" --quiet --id 200/7FE --count "$n" --duration-s 3 --log "$log" >/dev/null &
dump_pid=$!
sleep 0.2
# no controller on the private bus: tether-cmd sends once and gives up waiting for a status
"$(fault_bin tether-cmd)" --bus "$bus" "${key[@]}" --timeout-s 0.3 "${cmd[@]}" >/dev/null 2>&1 || true
wait "$dump_pid" || true
[[ -s $log ]] || fault_die "nothing captured (tether-cmd ${cmd[*]})" 1
fault_say "captured $(wc -l <"$log") frame(s) of tether-cmd ${cmd[*]}${key:+ (signed)} into $log"
