#!/usr/bin/env bash
# Fault campaign: runs every fault against the real rig (tether-plant + tether-fw, joined by
# tether-gw: controller on unix:ctl, plant on unix:plant) and prints one table row per scenario:
#   fault, detected, detection latency (cycles, sim s), mode entered, max and final angle error,
#   recovered, telemetry rows lost.
#   scripts/fault-campaign.sh [--mode lockstep|realtime|both] [--json] [--only a,b,...] [--quick]
#                             [--out DIR] [--vcan] [--junit FILE] [--law eq13|mintime]
#   --mode      lockstep (deterministic), realtime (time scale x1800), both (default)
#   --json      one JSON object per scenario (fault, detected, latency_cycles, recovered,
#               final_error_deg, rows_lost, ...) instead of the table
#   --quick     a small subset with a shorter run (the ctest test)
#   --vcan      also run the vcan-only scenarios (ip link down/up, cangw bit flips) inside
#               scripts/vcan-vm.sh (or natively where vcan0 exists)
#   --junit F   also write JUnit XML to F (one test case per scenario; scripts/test.sh counts it)
# Exit status: 0 when every scenario meets its expectation, 1 otherwise, 2 on bad arguments.
# Missing binaries are built in build/ first. The campaign is scripts/rig/campaign.py (its
# scenario table, the pass/fail rules); this wrapper only runs it.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
command -v python3 >/dev/null || { echo "fault-campaign: python3 is required" >&2; exit 1; }
export PYTHONPATH="$ROOT/scripts${PYTHONPATH:+:$PYTHONPATH}"
exec python3 -m rig.campaign "$@"
