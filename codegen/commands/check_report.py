"""The results of ``check``: a table on stdout, and on request JUnit XML (what CI services show as
test results) and JSON."""
from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

from ..version import __version__

SUITE = "uwcodegen check"
STATUS = {"pass": "PASS", "fail": "FAIL", "skip": "SKIP"}


def print_table(results) -> None:
    print(f"{'check':9s} {'result':6s} {'s':>6s}  summary")
    for r in results:
        print(f"{r.check:9s} {STATUS[r.status]:6s} {r.seconds:6.1f}  {r.summary}")
    for r in results:
        if r.status == "fail":
            print(f"\nFAIL {r.check}: {r.summary}")
            for line in (r.details or "").splitlines():
                print(f"  {line}")
            print(f"  what to do: {r.todo}")
        elif r.status == "skip" and r.todo:
            print(f"\nSKIP {r.check}: {r.todo}")
    counts = {s: sum(r.status == s for r in results) for s in STATUS}
    print(f"\ncheck: {counts['pass']} passed, {counts['fail']} failed, {counts['skip']} skipped")


def junit_xml(results, arm: str, folder: str) -> bytes:
    """One <testsuite> with a <testcase> per check; a failure's message is its summary, its text the
    details and what to do; a skip's message is its reason."""
    suite = ET.Element("testsuite", name=SUITE, tests=str(len(results)),
                       failures=str(sum(r.status == "fail" for r in results)), errors="0",
                       skipped=str(sum(r.status == "skip" for r in results)),
                       time=f"{sum(r.seconds for r in results):.1f}")
    props = ET.SubElement(suite, "properties")
    for name, value in (("arm", arm), ("generated", folder), ("uwcodegen", __version__)):
        ET.SubElement(props, "property", name=name, value=value)
    for r in results:
        case = ET.SubElement(suite, "testcase", classname=f"uwcodegen.check.{arm}", name=r.check, time=f"{r.seconds:.1f}")
        if r.status == "fail":
            ET.SubElement(case, "failure", message=r.summary, type="CheckFailed").text = \
                "\n".join(x for x in (r.details, f"what to do: {r.todo}") if x)
        elif r.status == "skip":
            ET.SubElement(case, "skipped", message=r.todo or r.summary)
        else:
            ET.SubElement(case, "system-out").text = r.summary
    root = ET.Element("testsuites", name=SUITE, tests=suite.get("tests"), failures=suite.get("failures"),
                      errors="0", skipped=suite.get("skipped"), time=suite.get("time"))
    root.append(suite)
    ET.indent(root)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True) + b"\n"


def json_report(results, arm: str, folder: str, level: str) -> str:
    return json.dumps({"arm": arm, "generated": folder, "level": level, "uwcodegen": __version__,
                       "passed": not any(r.status == "fail" for r in results),
                       "checks": [{"check": r.check, "status": r.status, "summary": r.summary, "todo": r.todo,
                                   "details": r.details, "seconds": r.seconds, "data": r.data} for r in results]},
                      indent=2, default=str) + "\n"


def write_reports(results, arm: str, folder: str, level: str, junit: str | None, json_path: str | None) -> list[Path]:
    written = []
    for path, content in ((junit, lambda: junit_xml(results, arm, folder)),
                          (json_path, lambda: json_report(results, arm, folder, level).encode())):
        if path:
            out = Path(path)
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_bytes(content())
            written.append(out)
    return written
