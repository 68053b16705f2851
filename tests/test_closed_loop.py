"""The main job end to end: C harness vs Python reference step by step, and the paper's ordering."""
import json

import numpy as np
import pytest

from codegen.harness_io import read_log
from codegen.run import first_difference, main_job
from codegen.simulate import RUNS

C_VS_PY_TOL = 1e-9        # rad, joint angles, every step of every run
SUB_MM = 1.0              # mm, median error of the extended SACD + observers


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    out = tmp_path_factory.mktemp("results")
    assert main_job(None, out) == 0
    return out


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
    every = first_difference(c_log, py_log, columns, 0.0)
    print(f"{run}: bit-identical logs: {every is None}" + ("" if every is None else f", first {every}"))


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
    from codegen.harness_io import read_reference, write_reference
    from codegen.trajectory import reference
    arm = codegen.default_arm()
    ref = reference(arm)
    write_reference(tmp_path / "ref.csv", arm, ref)
    back = read_reference(tmp_path / "ref.csv")
    for name in ("t", "q", "qd", "qdd", "p"):
        assert np.array_equal(getattr(ref, name), getattr(back, name)), f"{name} changed in the CSV round trip"
