#!/usr/bin/env bash
# rig_stall_detector's numbers go through the programs' CLI number helper (common/cli_number.hpp):
# a bad PERIOD_US / LOOPS / CPU / priority is one line "rig_stall_detector: error: ..." and exit 2,
# nothing run; a good short run prints its JSON line, with every late wake-up it counted timed.
#   rig_stall_detector_bad_numbers.sh RIG_STALL_DETECTOR
set -euo pipefail
sd=$1 fails=0
prog=$sd
. "$(dirname "$0")/lib/bad_number.sh"
bad PERIOD_US 1000x 10
bad PERIOD_US 5 10
bad LOOPS 1000 0
bad LOOPS 1000 " 5"
bad CPU 1000 10 1.5
bad CPU 1000 10 4096
bad FIFO_PRIO 1000 10 0 100
out=$("$sd" 1000 50)
python3 - "$out" <<'PY' || fails=1
import json, sys
d = json.loads(sys.argv[1])
assert d["period_us"] == 1000 and d["loops"] == 50, d
assert isinstance(d["late"], int) and d["late"] == len(d["late_first"]), d
assert d["max_us"] >= 0, d
for deadline, latency in d["late_first"]:
    assert deadline > 0 and latency >= 1000 * 1000, d
print("ok: a good run:", sys.argv[1][:120])
PY
exit "$fails"
