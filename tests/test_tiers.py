"""The test tiers of conftest.py: every row names a test that exists, and in CI a skip for want of a
tool .ci/run installs fails, inside a test or for a whole file at collection."""
import re
import sys

import pytest

from conftest import ALONE, CI_PROVIDES, TIERS, tiers_of, unit_of
from tools import REPO

pytest_plugins = ["pytester"]


@pytest.mark.parametrize("table,key", [("TIERS", k) for k in sorted(TIERS)] + [("ALONE", k) for k in sorted(ALONE)])
def test_every_tier_row_names_a_test(table, key):
    file, _, name = key.partition("::")
    path = REPO / "tests" / file
    assert path.exists(), f"conftest.{table} row {key!r}: no file tests/{file}"
    if name:
        base = name.split("[", 1)[0]
        assert re.search(rf"^def {re.escape(base)}\(", path.read_text(), re.M), \
            f"conftest.{table} row {key!r}: no test {base} in tests/{file}"


def test_a_file_is_one_xdist_unit_and_a_test_of_alone_its_own():
    assert unit_of("tests/test_campaign.py::test_resume_skips_completed_runs") == ("test_campaign.py", None)
    nodeid = "tests/test_plc.py::test_every_block_matches_the_c[six-double]"
    assert unit_of(nodeid) == ("tests/test_plc.py::test_every_block_matches_the_c(six-double)",
                               ALONE["test_plc.py::test_every_block_matches_the_c[six-double]"])
    assert unit_of("tests/test_plc.py::test_cli_writes_st_and_plcopen_xml") == ("test_plc.py", None)


def test_a_test_row_overrides_its_file_and_a_parametrisation_its_test():
    assert tiers_of("tests/test_embedded.py::test_report_firmware") == ("slow", "tools")
    assert tiers_of("tests/test_embedded.py::test_float_object_code_has_no_double") == ("tools",)
    assert tiers_of("tests/test_bad_inputs.py::test_bad_arm_file_is_refused_through_the_cli[products overflow float]") \
        == ("slow",)
    assert tiers_of("tests/test_bad_inputs.py::test_bad_arm_file_is_refused_through_the_cli[other]") == ()


SKIPPING = """
import pytest
def test_needs_qemu():
    pytest.skip("not installed: qemu-system-arm")
def test_needs_something_else():
    pytest.skip("not installed: a-tool-ci-does-not-install")
"""


def test_every_package_a_test_skips_without_that_ci_installs_is_in_ci_provides():
    """A module a test importorskips that pyproject's test extra installs (.ci/run installs the
    extra) must be in CI_PROVIDES, or CI skips that test silently (fmpy and toppra were missing)."""
    import importlib.metadata
    import tomllib
    extra = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["optional-dependencies"]["test"]
    installs = {re.split(r"[\[<>=!~ ]", req, maxsplit=1)[0].lower().replace("_", "-") for req in extra}
    wanted = {m.split(".")[0] for f in (REPO / "tests").glob("*.py")
              for m in re.findall(r'importorskip\("([\w.]+)"', f.read_text())}
    by_module = importlib.metadata.packages_distributions()
    assert wanted, "no importorskip found: the pattern is stale"
    for module in sorted(wanted):
        dists = {d.lower().replace("_", "-") for d in by_module.get(module, [])}
        if dists & installs:
            assert module in CI_PROVIDES, f"{module} (of {', '.join(sorted(dists))}, in the test extra): " \
                                          "missing from conftest.CI_PROVIDES"


def test_in_ci_a_skip_for_a_tool_ci_installs_fails(pytester, monkeypatch):
    """(Outside CI the same skips stay skips: every developer run without qemu shows that.)"""
    assert "qemu-system-arm" in CI_PROVIDES
    pytester.makeconftest((REPO / "tests" / "conftest.py").read_text())
    pytester.makepyfile(test_skips=SKIPPING)
    monkeypatch.setenv("CI", "true")
    result = pytester.runpytest("-p", "no:cacheprovider")
    result.assert_outcomes(failed=1, skipped=1)
    result.stdout.fnmatch_lines(["*CI must run this test*not installed: qemu-system-arm*"])


MODULE_SKIPS = {
    "test_needs_pinocchio": 'import pytest\npin = pytest.importorskip("pinocchio")\ndef test_rnea():\n    pass\n',
    "test_needs_other": 'import pytest\npytest.importorskip("a_module_ci_does_not_install")\n'
                        'def test_other():\n    pass\n',
}


@pytest.mark.parametrize("ci", ["true", None])
def test_a_file_skipped_at_collection_for_a_package_ci_installs_fails_in_ci(pytester, monkeypatch, ci):
    """The module-level ``pin = pytest.importorskip("pinocchio")`` of the Pinocchio cross-checks, with
    Pinocchio made unimportable: in CI the file's collection fails; outside CI it stays a skip."""
    assert "pinocchio" in CI_PROVIDES
    monkeypatch.setitem(sys.modules, "pinocchio", None)          # import pinocchio raises ImportError
    pytester.makeconftest((REPO / "tests" / "conftest.py").read_text())
    pytester.makepyfile(**MODULE_SKIPS)
    if ci:
        monkeypatch.setenv("CI", ci)
    else:
        monkeypatch.delenv("CI", raising=False)
    result = pytester.runpytest("-p", "no:cacheprovider", "--continue-on-collection-errors")
    if ci:
        result.assert_outcomes(errors=1, skipped=1)
        result.stdout.fnmatch_lines(["*CI must run the tests of test_needs_pinocchio.py*could not import 'pinocchio'*"])
    else:
        result.assert_outcomes(skipped=2)
