"""Loading the programs' outputs: telemetry CSVs and JSON summaries."""
import csv
import json
import math
import os


def read_csv(path, complete_only=True):
    """Rows of the CSV at path as dicts (column name -> text); [] when the file is missing.

    complete_only: drop rows with missing or extra fields (a process killed mid-write leaves a
    truncated last line)."""
    if not os.path.exists(path):
        return []
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if complete_only:
        rows = [r for r in rows if None not in r.values() and None not in r]
    return rows


def load_json(path):
    """The JSON document at path, or None when it is missing or not valid JSON."""
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def num(text):
    """text as a float; NaN when it is empty or not a number."""
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan
