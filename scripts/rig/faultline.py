"""The one machine-readable line each fault script (scripts/fault-*.sh) prints on stdout.

It is a JSON object with at least the keys "fault" (the script's fault, e.g. "partition") and
"sim_time_s" (the simulation time at which the fault took effect, or null when the script
could not know it); the keys are listed in scripts/lib/fault-common.sh's header. Other lines of
the scripts' output are text for people.
"""
import json


def parse(line):
    """The fault record of one output line (a dict), or None when the line is not one."""
    text = line.strip()
    if not text.startswith("{"):
        return None
    try:
        rec = json.loads(text)
    except ValueError:
        return None
    if not isinstance(rec, dict) or not isinstance(rec.get("fault"), str) or "sim_time_s" not in rec:
        return None
    return rec


def injection_time(rec):
    """The record's simulation time (seconds) as a float, or None when it has none."""
    t = rec.get("sim_time_s") if rec else None
    if isinstance(t, bool) or not isinstance(t, (int, float)):
        return None
    return float(t)
