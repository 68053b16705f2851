"""Faults in the closed loop: each case within its stated bound, finite voltages, C == Python."""
import json

import numpy as np
import pytest

import codegen
from codegen.commands.faults import run_faults
from codegen.model.drives import controller_step
from codegen.simulation.faults import FAULT_CASES, Rng, quantize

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
