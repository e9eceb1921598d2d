#!/usr/bin/env bash
# Node faults on the plant or the controller, by pid file (or pid):
#   scripts/fault-node.sh freeze  --pid-file run/plant.pid [--duration-s 5]   SIGSTOP; undo SIGCONT
#   scripts/fault-node.sh kill    --pid-file run/fw.pid  [--restart-cmd 'CMD'] [--duration-s 2]
#        SIGKILL; undo: runs --restart-cmd in the background (writes the new pid to the pid file)
#   scripts/fault-node.sh restart --pid-file run/fw.pid --restart-cmd 'CMD'   SIGTERM, then CMD at once
# --gw SOCKET (a running tether-gw --control SOCKET): its simulation time goes into the JSON line.
# --expect NAME: signal only a process whose command line holds NAME (e.g. tether-plant). A pid
# file is trusted only for a process that started before the file was written (else the pid
# was reused by an unrelated process): refused, exit 1, nothing signalled.
set -euo pipefail
source "$(dirname "$0")/lib/fault-common.sh"
action=${1:-}; shift || true
pid="" pidfile="" cmd="" dur=0 expect=""
while (($#)); do
  fault_need_value "$@"
  case $1 in
    --pid) pid=$2; shift 2 ;;
    --pid-file) pidfile=$2; shift 2 ;;
    --restart-cmd) cmd=$2; shift 2 ;;
    --gw) FAULT_GW_SOCK=$2; shift 2 ;;
    --expect) expect=$2; shift 2 ;;
    --duration-s) dur=$2; shift 2 ;;
    -h|--help) fault_help; exit 0 ;;
    *) fault_usage_die "unknown argument '$1'" ;;
  esac
done
fault_is_number "$dur" || fault_usage_die "--duration-s must be a number of seconds"
restart() {
  [[ -n $cmd ]] || return 0
  bash -c "$cmd" </dev/null &
  local np=$!
  [[ -n $pidfile ]] && echo "$np" >"$pidfile"
  fault_say "restarted: pid $np ($cmd)"
}
case $action in
  freeze)
    p=$(fault_pid "$pid" "$pidfile" "$expect")
    kill -STOP "$p"
    fault_on_undo "kill -CONT $p"
    fault_say "process $p frozen (SIGSTOP)"
    fault_report freeze "" "$p"
    fault_hold "$dur" ;;
  kill)
    p=$(fault_pid "$pid" "$pidfile" "$expect")
    kill -KILL "$p"
    fault_say "process $p killed (SIGKILL)"
    if [[ -n $cmd ]]; then
      fault_on_undo "restart"
      fault_report kill "" "$p"
      fault_hold "$dur"
    else
      fault_say "undo: restart it by hand (no --restart-cmd given)"
      fault_report kill "" "$p"
    fi ;;
  restart)
    [[ -n $cmd ]] || fault_usage_die "restart needs --restart-cmd"
    p=$(fault_pid "$pid" "$pidfile" "$expect")
    kill -TERM "$p"
    for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    fault_say "process $p stopped (SIGTERM)"
    restart
    fault_report restart "" "$p" ;;
  *) fault_usage_die "action must be freeze, kill or restart" ;;
esac
