"""The C harness refuses bad input files with a clear message, a non-zero exit, and no output."""
import subprocess

import numpy as np
import pytest

import codegen
from codegen.simulation.closed_loop import RUNS
from codegen.simulation.harness import build_harness
from codegen.simulation.harness_io import scenario_text

from tools import REPO, require_tools

SHORT_REF = REPO / "c_harness" / "tests" / "short_reference.csv"
SHORT_SCENARIO = REPO / "c_harness" / "tests" / "short.scenario"


@pytest.fixture(scope="module")
def harness(tmp_path_factory):
    build = tmp_path_factory.mktemp("hbuild")
    return build_harness(REPO / "generated" / "puma3", "puma3", build)


def test_ctest_cases_of_the_harness_pass(harness):
    """The harness's own CMake tests (c_harness/CMakeLists.txt: short scenario, refusals)."""
    require_tools("ctest")
    proc = subprocess.run(["ctest", "--output-on-failure"], capture_output=True, text=True, cwd=harness.parent)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "100% tests passed" in proc.stdout and "0 tests failed" in proc.stdout, proc.stdout


def _run(harness, ref, scenario, out):
    return subprocess.run([str(harness), str(ref), str(scenario), str(out)], capture_output=True, text=True)


def test_committed_short_inputs_run(harness, tmp_path):
    proc = _run(harness, SHORT_REF, SHORT_SCENARIO, tmp_path / "out.csv")
    assert proc.returncode == 0, proc.stderr
    assert len((tmp_path / "out.csv").read_text().splitlines()) == len(SHORT_REF.read_text().splitlines())


def test_short_scenario_is_current():
    """The committed ctest scenario belongs to the committed arm (hash, initial state layout)."""
    arm = codegen.default_arm()
    text = SHORT_SCENARIO.read_text()
    assert f"arm_sha256 = {arm.sha256}" in text


def _edited_reference(tmp_path, row, column, value):
    """The short reference with one cell (0-based row of the file, 0-based column) replaced."""
    lines = SHORT_REF.read_text().splitlines()
    cells = lines[row].split(",")
    cells[column] = value
    lines[row] = ",".join(cells)
    ref = tmp_path / "ref.csv"
    ref.write_text("\n".join(lines) + "\n")
    return ref


def _refused(proc, out, *fragments):
    assert proc.returncode == 2, f"exit {proc.returncode}: {proc.stderr}"
    for f in fragments:
        assert f in proc.stderr, f"'{f}' not in: {proc.stderr}"
    assert not out.exists() and not out.with_name(out.name + ".tmp").exists(), "partial output left behind"


def test_missing_reference_file(harness, tmp_path):
    out = tmp_path / "out.csv"
    _refused(_run(harness, tmp_path / "nope.csv", SHORT_SCENARIO, out), out, "nope.csv", "cannot open")


def test_wrong_column_count(harness, tmp_path):
    lines = SHORT_REF.read_text().splitlines()
    lines[5] = lines[5].rsplit(",", 1)[0]
    ref = tmp_path / "ref.csv"
    ref.write_text("\n".join(lines) + "\n")
    out = tmp_path / "out.csv"
    _refused(_run(harness, ref, SHORT_SCENARIO, out), out, "line 6", "expected 13 columns, got 12")


@pytest.mark.parametrize("row,column,value", [(9, 4, "nan"), (3, 7, "inf"), (12, 1, "-inf"), (7, 2, "1.5e")])
def test_non_finite_or_bad_number_in_reference(harness, tmp_path, row, column, value):
    ref = _edited_reference(tmp_path, row, column, value)
    out = tmp_path / "out.csv"
    _refused(_run(harness, ref, SHORT_SCENARIO, out), out, f"line {row + 1}, column {column + 1}",
             "not a finite number")


@pytest.mark.parametrize("header", ["t[ms]", "time[s]"])
def test_wrong_header_or_units(harness, tmp_path, header):
    ref = _edited_reference(tmp_path, 0, 0, header)
    out = tmp_path / "out.csv"
    _refused(_run(harness, ref, SHORT_SCENARIO, out), out, "line 1", "expected the header 't[s],q_d0[rad]")


def test_truncated_reference(harness, tmp_path):
    text = SHORT_REF.read_text()
    ref = tmp_path / "ref.csv"
    ref.write_text(text[: len(text) // 2])          # cut in the middle of a row
    out = tmp_path / "out.csv"
    proc = _run(harness, ref, SHORT_SCENARIO, out)
    _refused(proc, out, "ref.csv line")


def test_time_column_off_the_control_period(harness, tmp_path):
    ref = _edited_reference(tmp_path, 20, 0, "0.5")
    out = tmp_path / "out.csv"
    _refused(_run(harness, ref, SHORT_SCENARIO, out), out, "line 21", "expected 0.0019")


def test_fault_key_out_of_range(harness, tmp_path):
    scen = tmp_path / "s.scenario"
    scen.write_text(SHORT_SCENARIO.read_text() + "jitter = 2\n")
    out = tmp_path / "out.csv"
    _refused(_run(harness, SHORT_REF, scen, out), out, "'jitter' = 2 is outside [0, 1]")


def test_nan_in_scenario(harness, tmp_path):
    text = SHORT_SCENARIO.read_text().replace("control_period = 0.0001", "control_period = nan")
    scen = tmp_path / "s.scenario"
    scen.write_text(text)
    out = tmp_path / "out.csv"
    _refused(_run(harness, SHORT_REF, scen, out), out, "control_period", "finite number")


def test_scenario_for_another_arm_is_refused(harness, tmp_path):
    setup = codegen.default_setup()
    text = scenario_text(setup, RUNS[0], np.zeros(9)).replace(setup.arm.sha256, "0" * 64)
    scen = tmp_path / "s.scenario"
    scen.write_text(text)
    out = tmp_path / "out.csv"
    _refused(_run(harness, SHORT_REF, scen, out), out, "not the arm this model was generated from")


def test_unknown_scenario_key(harness, tmp_path):
    scen = tmp_path / "s.scenario"
    scen.write_text(SHORT_SCENARIO.read_text() + "gain = 3\n")
    out = tmp_path / "out.csv"
    _refused(_run(harness, SHORT_REF, scen, out), out, "unknown key 'gain'")
