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
