"""JUnit XML (what ctest --output-junit writes, and scripts/test.sh counts)."""
import os
from xml.sax.saxutils import escape, quoteattr


def write(path, suite, cases):
    """Writes one <testsuite name=suite> to path (folders created). cases: dicts with keys
    name, classname (default suite), time_s, failure (message, or None when it passed) and
    system_out (text)."""
    failures = sum(1 for c in cases if c.get("failure") is not None)
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<testsuite name={quoteattr(suite)} tests="{len(cases)}" failures="{failures}">']
    for c in cases:
        body = "" if c.get("failure") is None else f"<failure message={quoteattr(c['failure'])}/>"
        out = escape(c.get("system_out", ""))
        lines.append(f'  <testcase classname={quoteattr(c.get("classname", suite))} name={quoteattr(c["name"])} '
                     f'time="{c.get("time_s", 0)}">{body}<system-out>{out}</system-out></testcase>')
    lines.append("</testsuite>")
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


def failures(path):
    """(suite, case name, first line of the failure message) for every failed or errored
    <testcase> in a JUnit file (ctest's, or one written above)."""
    import xml.etree.ElementTree as ET
    root = ET.parse(path).getroot()
    suites = [root] if root.tag == "testsuite" else root.findall("testsuite")
    out = []
    for s in suites:
        for c in s.findall("testcase"):
            bad = c.find("failure")
            if bad is None:
                bad = c.find("error")
            if bad is None:
                continue
            msg = (bad.get("message") or bad.text or "").strip().splitlines()
            out.append((s.get("name", ""), c.get("name", ""), msg[0] if msg else ""))
    return out


def main(argv):
    """python3 -m rig.junit FILE...: one line per failed case, "FAILED suite: name: message";
    exit 1 when a file cannot be read."""
    rc = 0
    for path in argv:
        try:
            for suite, name, msg in failures(path):
                print(f"FAILED {suite}: {name}" + (f": {msg[:200]}" if msg else ""))
        except Exception as e:  # a malformed file is reported, not a traceback (ParseError, OSError)
            print(f"junit: error: {path}: {e}")
            rc = 1
    return rc


if __name__ == "__main__":
    import sys
    sys.exit(main(sys.argv[1:]))
