#!/usr/bin/env bash
# Delays one frame identifier (fixed + uniform jitter, wall ms), through a running tether-gw.
#   scripts/fault-delay.sh --gw /tmp/gw.sock --id 0x110 --ms 50 [--jitter-ms 20] [--dir ab] [--duration-s 10]
# Undo: removes the gateway rule.
set -euo pipefail
source "$(dirname "$0")/lib/fault-common.sh"
id="" ms="" jitter=0 dir=both dur=0
fault_parse_rule_args "--id=id --ms=ms --jitter-ms=jitter --dir=dir --duration-s=dur" "$@"
fault_is_number "$ms" || fault_usage_die "--ms MILLISECONDS is required"
fault_is_number "$dur" || fault_usage_die "--duration-s must be a number of seconds"
fault_gw_rule delay "id=$id" "ms=$ms" "jitter_ms=$jitter" "dir=$dir"
fault_say "delaying id $id by $ms ms +- $jitter ms ($dir)"
fault_report delay "" "$id"
fault_hold "$dur"
