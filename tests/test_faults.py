"""Faults in the closed loop: each case within its stated bound, finite voltages, C == Python."""
import json

import numpy as np
import pytest

import codegen
import codegen.commands.faults as faults_command
from codegen.commands.cli import main
from codegen.commands.faults import run_faults, stated_nominal
from codegen.model.drives import controller_step
from codegen.simulation.faults import FAULT_CASES, NOMINAL_MM, Rng, bound_for, case_bounds, quantize

NOMINAL_TOL = 1e-3      # relative: the built-in arm's measured nominal against NOMINAL_MM (1.171 mm, rounded)

pytestmark = pytest.mark.filterwarnings("ignore:.*triangle inequality")


@pytest.fixture(scope="module")
def summary(tmp_path_factory):
    out = tmp_path_factory.mktemp("faults")
    run_faults(codegen.default_setup(), out)
    return json.loads((out / "faults.json").read_text())


@pytest.mark.parametrize("case", [c.name for c in FAULT_CASES])
def test_fault_case_within_bound(summary, case):
    r = summary["cases"][case]
    assert r["voltages_finite"], f"{case}: a non-finite voltage"
    assert r["max_mm"] <= r["bound_mm"], f"{case}: max gripper error {r['max_mm']:.3f} mm > {r['bound_mm']} mm"
    assert r["c_python_bit_identical"], f"{case}: the C harness and the Python reference differ"


def test_the_built_in_arm_is_judged_by_the_stated_bounds_at_its_checked_nominal(summary):
    """No bound moves with this run's result: each is the stated one, and the nominal the bounds of
    other arms scale against is what the built-in arm measures."""
    assert summary["nominal"]["stated_mm"] == NOMINAL_MM and summary["failed"] == [], summary["failed"]
    for case in FAULT_CASES:
        assert summary["cases"][case.name]["bound_mm"] == case.bound_mm, f"{case.name}: the stated bound moved"
    measured = summary["nominal"]["measured_mm"]
    assert abs(measured / NOMINAL_MM - 1) <= NOMINAL_TOL, \
        f"the built-in arm's nominal is {measured:.4f} mm, NOMINAL_MM {NOMINAL_MM}: re-measure the bounds' reference"


def test_faults_exits_1_when_every_error_doubles(tmp_path, monkeypatch, capsys):
    """A regression that makes every error larger, the nominal too: with bounds scaled by the nominal
    measured in the same run it passed (the fault-free case could never fail)."""
    stats = faults_command.error_stats

    def doubled(*args, **kwargs):
        return {**stats(*args, **kwargs), "max_mm": 2 * stats(*args, **kwargs)["max_mm"]}
    monkeypatch.setattr(faults_command, "error_stats", doubled)
    assert main(["faults", "--only", "none", "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert "failed" in err and "none" in err, err
    assert json.loads((tmp_path / "faults.json").read_text())["failed"] == ["none"]


def test_bounds_are_judged_at_a_stated_nominal_and_scale_with_the_measured_one_only_without():
    """The built-in arm (its file, the paper's path) states its nominal; another arm's bounds scale
    with the nominal given (--nominal-mm), the fault-free case judged too, or else with the measured
    one, the fault-free case then their reference and not judged."""
    setup = codegen.default_setup()
    assert stated_nominal(setup, None, None)[0] == NOMINAL_MM
    assert stated_nominal(setup, "examples/trajectories/puma3_line.toml", None)[0] is None
    assert stated_nominal(setup, None, 2.5)[0] == 2.5
    at_stated = case_bounds(FAULT_CASES, 5.0, NOMINAL_MM)
    assert at_stated == {c.name: c.bound_mm for c in FAULT_CASES}, "the measured 5 mm moved a stated bound"
    given = case_bounds(FAULT_CASES, 5.0, 2.5)
    assert given == {c.name: bound_for(c, 2.5) for c in FAULT_CASES} and given["none"] < 5.0
    measured = case_bounds(FAULT_CASES, 5.0, None)
    assert measured["none"] is None and all(measured[c.name] == bound_for(c, 5.0) for c in FAULT_CASES[1:])


def test_saturation_limits_voltage(summary):
    assert summary["cases"]["saturation"]["max_abs_u_V"] <= 0.45 + 1e-12


def test_anti_windup_freezes_integral_when_saturated():
    setup = codegen.default_setup()
    f = controller_step(setup.arm, setup.controller)
    z = np.zeros(3)
    q_d = np.array([0.5, 0.5, 0.5])            # a large error: the PID saturates the voltage
    args = dict(q=z, x2=z, I=z, q_d=q_d, qd_d=z, qdd_d=z, state=np.zeros(9), mode=[0, 0, 0])
    free = f(**args, u_limit=0)
    held = f(**args, u_limit=0.1)
    assert np.allclose(np.array(held["u"]).ravel(), 0.1)
    assert np.allclose(np.array(held["state_next"]).ravel()[6:], 0.0), "integral must not wind up"
    assert np.all(np.array(free["state_next"]).ravel()[6:] > 0), "unsaturated: the integral integrates"


def test_rng_and_quantizer():
    a, b = Rng(7), Rng(7)
    xs = [a.normal() for _ in range(20000)]
    assert xs[:5] == [b.normal() for _ in range(5)], "deterministic for a seed"
    assert abs(np.mean(xs)) < 0.03 and abs(np.std(xs) - 1) < 0.03
    rng = Rng(3)
    u = [rng.uniform() for _ in range(20000)]
    assert all(0 < v <= 1 for v in u), "uniform draws lie in (0, 1]"
    assert len(set(u)) == len(u), "successive draws of one generator are distinct"
    assert abs(np.mean(u) - 0.5) < 0.01 and abs(np.var(u) - 1 / 12) < 0.005, "uniform mean 1/2, variance 1/12"
    assert Rng(3).uniform() == u[0] and Rng(4).uniform() != u[0], "a seed fixes the sequence"
    step = 2 * np.pi / 4096
    assert quantize(0.4 * step, 4096) == 0.0 and quantize(0.6 * step, 4096) == step
