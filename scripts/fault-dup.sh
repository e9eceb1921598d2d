#!/usr/bin/env bash
# Duplicates one frame identifier (the receiver's E2E check sees REPEATED), through tether-gw.
#   scripts/fault-dup.sh --gw /tmp/gw.sock --id 0x110 [--copies 1] [--p 1] [--duration-s 10]
# Undo: removes the gateway rule.
set -euo pipefail
source "$(dirname "$0")/lib/fault-common.sh"
id="" copies=1 p=1 dur=0
fault_parse_rule_args "--id=id --copies=copies --p=p --duration-s=dur" "$@"
fault_is_number "$dur" || fault_usage_die "--duration-s must be a number of seconds"
fault_gw_rule dup "id=$id" "copies=$copies" "p=$p"
fault_say "duplicating id $id ($copies extra copies, p=$p)"
fault_report dup "" "$id"
fault_hold "$dur"
