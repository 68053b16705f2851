"""The main job end to end, run as a user runs it (``python -m codegen run`` in the checkout, default
output folder): C harness vs Python reference step by step, the paper's ordering, and a clean
``git status`` afterwards."""
import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

from codegen.simulation.closed_loop import RUNS
from codegen.simulation.compare import first_difference
from codegen.simulation.harness_io import read_log

from tools import REPO

C_VS_PY_TOL = 1e-9        # rad, joint angles, every step of every run
SUB_MM = 1.0              # mm, median error of the extended SACD + observers


def git_status() -> set[str] | str:
    """The lines of ``git status --porcelain``, or, when git fails (e.g. "dubious ownership" of a
    checkout another user owns), its message: a failing git must not read as a clean tree."""
    proc = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain"], capture_output=True, text=True)
    return set(proc.stdout.splitlines()) if proc.returncode == 0 else \
        f"git status failed (exit {proc.returncode}): {proc.stderr.strip()}"


@pytest.fixture(scope="module")
def main_job_run():
    before = git_status()
    proc = subprocess.run([sys.executable, "-m", "codegen", "run"], capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc, before, git_status()


@pytest.fixture(scope="module")
def results(main_job_run):
    return REPO / "results"


def test_main_job_leaves_git_status_clean(main_job_run):
    """Everything the main job writes goes to results/, which git ignores (CI: status empty before and after)."""
    if shutil.which("git") is None or not (REPO / ".git").exists():
        pytest.skip("not a git checkout")
    _, before, after = main_job_run
    for when, status in (("before", before), ("after", after)):
        assert isinstance(status, set), f"{when} the main job: {status}; nothing was checked"
    assert after == before, f"the main job changed git status: {sorted(after - before)}"


def test_main_job_reports_progress(main_job_run):
    proc = main_job_run[0]
    stages = [l for l in proc.stdout.splitlines() if l.startswith("[") and " s] " in l]
    assert len(stages) >= 5, f"the main job should print its stages with elapsed time:\n{proc.stdout}"


@pytest.mark.parametrize("run", [r.name for r in RUNS])
def test_c_harness_matches_python_step_by_step(results, run):
    columns, c_log = read_log(results / f"{run}.csv")
    _, py_log = read_log(results / f"{run}_python.csv")
    assert c_log.shape == py_log.shape, f"{run}: C log {c_log.shape} vs Python {py_log.shape}"
    n = (len(columns) - 5) // 6
    angles = slice(1, 1 + n)
    first = first_difference(c_log[:, angles], py_log[:, angles], columns[angles], C_VS_PY_TOL)
    assert first is None, (f"{run}: C and Python first differ by more than {C_VS_PY_TOL:g} rad at step "
                           f"{first[0]} (t = {c_log[first[0], 0]:.4f} s) in {first[1]}: {first[2]:.3e}")
    # same CasADi graphs in the same operation order, IEEE doubles, 17-digit text: bit for bit
    every = first_difference(c_log, py_log, columns, 0.0)
    assert every is None, (f"{run}: C and Python logs are not bit-identical: first difference at step {every[0]} "
                           f"in {every[1]}: {every[2]:.3e}")


def test_paper_ordering(results):
    runs = json.loads((results / "summary.json").read_text())["runs"]
    pid, sacd, obs, ext = (runs[r.name] for r in RUNS)
    for key in ("max_mm", "median_mm"):
        assert pid[key] > sacd[key] > obs[key], (
            f"{key}: PID {pid[key]:.3f} > SACD {sacd[key]:.3f} > SACD+observer {obs[key]:.3f} does not hold")
    assert ext["median_mm"] < SUB_MM, f"extended SACD + observers median {ext['median_mm']:.3f} mm >= {SUB_MM} mm"


def test_outputs_written(results):
    summary = json.loads((results / "summary.json").read_text())
    for r in RUNS:
        s = summary["runs"][r.name]
        assert set(s) >= {"max_mm", "median_mm", "c_vs_python_max_dq_rad"}
        assert (results / f"{r.name}.csv").stat().st_size > 0
    assert (results / "figure1.png").stat().st_size > 10_000
    columns, log = read_log(results / "sacd_observer.csv")
    assert np.all(np.isfinite(log))
    # the observer estimate is active and finite, and after the friction step it grows
    n = (len(columns) - 5) // 6
    p_hat = log[:, 1 + 5 * n:1 + 6 * n]
    t = log[:, 0]
    before = np.abs(p_hat[(t > 1.5) & (t < 2.0)]).mean()
    after = np.abs(p_hat[(t > 2.1) & (t < 2.3)]).mean()
    assert after > before, f"|P_hat| before the friction step {before:.4f}, after {after:.4f} N m"


def test_reference_table_round_trips_exactly(tmp_path):
    """Both sides read the same table; 17 significant digits make the text exact."""
    import codegen
    from codegen.simulation.harness_io import read_reference, write_reference
    from codegen.simulation.trajectory import reference
    setup = codegen.default_setup()
    ref = reference(setup)
    write_reference(tmp_path / "ref.csv", setup.arm, ref)
    back = read_reference(tmp_path / "ref.csv")
    for name in ("t", "q", "qd", "qdd", "p"):
        assert np.array_equal(getattr(ref, name), getattr(back, name)), f"{name} changed in the CSV round trip"
