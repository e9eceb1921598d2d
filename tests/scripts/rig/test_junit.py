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


def test_failures_lists_failed_cases_of_our_files_and_of_ctest_files(tmp_path):
    ours = tmp_path / "campaign.xml"
    junit.write(str(ours), "fault_campaign", [
        {"name": "lockstep.ok", "failure": None},
        {"name": "rt.sigstop", "failure": "deviation 3.1 deg > 2\nmore"},
    ])
    assert junit.failures(str(ours)) == [("fault_campaign", "rt.sigstop", "deviation 3.1 deg > 2")]
    ctest = tmp_path / "release.xml"
    ctest.write_text('<?xml version="1.0" encoding="UTF-8"?>\n<testsuite name="Linux" tests="2" failures="1">'
                     '<testcase name="a" status="run"/><testcase name="b" status="fail">'
                     '<failure message="Failed"/></testcase></testsuite>\n')
    assert junit.failures(str(ctest)) == [("Linux", "b", "Failed")]


def test_main_prints_one_line_per_failure_and_reports_unreadable_files(tmp_path, capsys):
    ours = tmp_path / "c.xml"
    junit.write(str(ours), "s", [{"name": "x", "failure": "why"}])
    assert junit.main([str(ours)]) == 0
    assert capsys.readouterr().out == "FAILED s: x: why\n"
    bad = tmp_path / "bad.xml"
    bad.write_text("<testsuite")
    assert junit.main([str(bad)]) == 1
    assert capsys.readouterr().out.startswith("junit: error: ")
