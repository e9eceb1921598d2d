#!/usr/bin/env bash
# Reorders one frame identifier: a matching frame is held and released after the next frame
# of the same direction (or after --hold-ms), through tether-gw.
#   scripts/fault-reorder.sh --gw /tmp/gw.sock --id 0x110 [--p 0.5] [--hold-ms 100] [--duration-s 10]
# Undo: removes the gateway rule.
set -euo pipefail
source "$(dirname "$0")/lib/fault-common.sh"
id="" p=1 hold=100 dur=0
fault_parse_rule_args "--id=id --p=p --hold-ms=hold --duration-s=dur" "$@"
fault_is_number "$dur" || fault_usage_die "--duration-s must be a number of seconds"
fault_gw_rule reorder "id=$id" "p=$p" "hold_ms=$hold"
fault_say "reordering id $id (p=$p)"
fault_report reorder "" "$id"
fault_hold "$dur"
