import xml.etree.ElementTree as ET

from rig import junit


def test_junit_counts_failures_and_escapes_text(tmp_path):
    path = tmp_path / "sub" / "campaign.xml"
    junit.write(str(path), "fault_campaign", [
        {"classname": "fault_campaign", "name": "lockstep.baseline", "time_s": 4.2, "failure": None,
         "system_out": '{"fault": "baseline"}'},
        {"classname": "fault_campaign", "name": "lockstep.a<b>", "time_s": 1, "failure": 'not "detected" & more',
         "system_out": "<tag>"},
    ])
    text = path.read_text()
    assert text.startswith('<?xml version="1.0" encoding="UTF-8"?>\n')
    suite = ET.fromstring(text.split("\n", 1)[1])
    assert suite.tag == "testsuite" and suite.get("name") == "fault_campaign"
    assert suite.get("tests") == "2" and suite.get("failures") == "1"
    ok, bad = suite.findall("testcase")
    assert ok.find("failure") is None and ok.get("time") == "4.2"
    assert ok.find("system-out").text == '{"fault": "baseline"}'
    assert bad.get("name") == "lockstep.a<b>"
    assert bad.find("failure").get("message") == 'not "detected" & more'
    assert bad.find("system-out").text == "<tag>"


def test_junit_with_no_cases_is_an_empty_suite(tmp_path):
    path = tmp_path / "empty.xml"
    junit.write(str(path), "s", [])
    suite = ET.fromstring(path.read_text().split("\n", 1)[1])
    assert suite.get("tests") == "0" and suite.get("failures") == "0"
