#!/usr/bin/env bash
# rig_bus_pingpong's numbers go through the programs' CLI number helper (common/cli_number.hpp):
# a bad ROUNDS / CPU / priority is one line "rig_bus_pingpong: error: ..." and exit 2, nothing run;
# good ones run (a short unpinned ping-pong prints its JSON).
#   rig_pingpong_bad_numbers.sh RIG_BUS_PINGPONG
set -euo pipefail
pp=$1 fails=0
prog=$pp
. "$(dirname "$0")/lib/bad_number.sh"
bad ROUNDS unix:pp-bad-$$ 10x
bad ROUNDS unix:pp-bad-$$ 0x10
bad ROUNDS unix:pp-bad-$$ 0
bad ROUNDS unix:pp-bad-$$ " 5"
bad ROUNDS unix:pp-bad-$$ 99999999999999999999999
bad CPU_A unix:pp-bad-$$ 10 1.5 0
bad CPU_B unix:pp-bad-$$ 10 0 4096
bad RT_A unix:pp-bad-$$ 10 0 0 0 70
bad RT_B unix:pp-bad-$$ 10 0 0 80 100
bad "CPU_A with CPU_B" unix:pp-bad-$$ 10 0
bad "RT_A with RT_B" unix:pp-bad-$$ 10 0 0 80
out=$("$pp" unix:pp-good-$$ 200)
[[ $out == *'"rounds":200,'*'"round_trips_per_s":'* ]] || { echo "FAIL: a good run printed '$out'"; fails=1; }
exit "$fails"
