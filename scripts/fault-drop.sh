#!/usr/bin/env bash
# Drops a fraction of one frame identifier, through a running tether-gw (both bus kinds).
#   scripts/fault-drop.sh --gw /tmp/gw.sock --id 0x110 --p 0.3 [--dir ab|ba|both] [--duration-s 10]
# Undo: removes the gateway rule (at the end of --duration-s, or on Ctrl-C).
set -euo pipefail
source "$(dirname "$0")/lib/fault-common.sh"
id="" p=1 dir=both dur=0
fault_parse_rule_args "--id=id --p=p --dir=dir --duration-s=dur" "$@"
fault_is_number "$dur" || fault_usage_die "--duration-s must be a number of seconds"
fault_gw_rule drop "id=$id" "p=$p" "dir=$dir"
fault_say "dropping fraction $p of id $id ($dir)"
fault_report drop "" "$id"
fault_hold "$dur"
