"""The plant's integrators and variants: accuracy against a fine RK4, and agreement between the
loaded, unloaded and batched plant steps."""
from dataclasses import replace

import numpy as np
import pytest

import codegen
from codegen.model.plant import TABLEAUS, _runge_kutta, plant_ode, plant_step, plant_step_batch, true_arm
from codegen.simulation.closed_loop import RUNS, LoopFunctions, simulate
from codegen.simulation.trajectory import reference

DQ_TOL = 1e-6                 # rad, default integrator vs RK4 with 10 substeps over the whole run (issue 12)
UNLOADED_TOL = 1e-15          # relative, plant_step at payload 0 vs plant_step_unloaded
CALLED_ODE_TOL = 1e-14        # relative, the step calling its ODE function vs the ODE inlined per stage (the
                              # layout before issue 32: the same arithmetic, other rounding where CasADi folded
                              # across the stages)
FINE_SUBSTEPS = 10

pytestmark = pytest.mark.filterwarnings("ignore:.*triangle inequality")


@pytest.fixture(scope="module")
def setup_and_reference():
    setup = codegen.default_setup()
    return setup, reference(setup)


def joint_paths(setup, ref, **scenario):
    s = replace(setup, scenario=replace(setup.scenario, **scenario))
    return simulate(s, ref, RUNS[3], LoopFunctions.of(s))[:, 1:1 + setup.arm.n]


def test_default_integrator_within_tolerance_of_fine_rk4(setup_and_reference):
    setup, ref = setup_and_reference
    assert setup.scenario.plant_integrator == "rk3"
    fine = joint_paths(setup, ref, plant_integrator="rk4", plant_substeps=FINE_SUBSTEPS)
    dq = np.abs(joint_paths(setup, ref) - fine).max()
    print(f"rk3 (1 step per period) vs rk4 x {FINE_SUBSTEPS}: max |dq| = {dq:.2e} rad")
    assert dq <= DQ_TOL, f"rk3 joint paths off the RK4 x {FINE_SUBSTEPS} reference by {dq:.2e} rad > {DQ_TOL:.0e}"


def test_unloaded_plant_equals_plant_at_zero_payload():
    setup = codegen.default_setup()
    loaded, unloaded = plant_step(setup.arm, setup.scenario), plant_step(setup.arm, setup.scenario, with_payload=False)
    rng = np.random.default_rng(3)
    for _ in range(20):
        x, u = rng.uniform(-1, 1, 3 * setup.arm.n), rng.uniform(-5, 5, setup.arm.n)
        a = np.array(loaded(x, u, 1.2, 1e-4, 0.0)).ravel()
        b = np.array(unloaded(x, u, 1.2, 1e-4)).ravel()
        rel = np.abs(a - b).max() / np.abs(a).max()
        assert rel <= UNLOADED_TOL, f"plant_step(payload=0) vs plant_step_unloaded: {rel:.2e} relative"


def test_batched_plant_rows_are_single_plants():
    setup = codegen.default_setup()
    batch, one = plant_step_batch(setup.arm, setup.scenario, 4)
    rng = np.random.default_rng(4)
    n = setup.arm.n
    x, u = rng.uniform(-1, 1, (4, 3 * n)), rng.uniform(-5, 5, (4, n))
    scale, dt = np.array([1.0, 1.2, 0.8, 1.0]), np.array([1e-4, 5e-5, 1e-4, 2e-4])
    rows = np.array(batch(x, u, scale, dt))
    for lane in range(4):
        single = np.array(one(x[lane], u[lane], scale[lane], dt[lane])).ravel()
        assert np.array_equal(rows[lane], single), f"lane {lane}: batched row != plant_step_unloaded"


def test_the_ode_called_per_stage_is_the_ode_inlined_per_stage():
    """plant_step calls its ODE once per Runge-Kutta stage (one C function, not three copies): the
    values are those of the same step with the ODE inlined, within CALLED_ODE_TOL."""
    import casadi as ca
    setup = codegen.default_setup()
    arm, sc, n = setup.arm, setup.scenario, setup.arm.n
    plant, _ = true_arm(arm, sc)
    x, u, scale, dt, payload = (ca.SX.sym(s, k) for s, k in (("x", 3 * n), ("u", n), ("s", 1), ("dt", 1), ("m", 1)))
    xs = ca.SX.sym("xs", 3 * n)
    ode = ca.Function("ode", [xs, u, scale, payload], [plant_ode(plant, sc, xs, u, scale, payload)])   # inlined
    x_next = _runge_kutta(lambda z: ode(z, u, scale, payload), x, dt, TABLEAUS[sc.plant_integrator])
    inlined = ca.Function("inlined", [x, u, scale, dt, payload], [x_next], {"cse": True})
    called = plant_step(arm, sc)
    assert called.get_function() != [], "the step calls its ODE as a function"
    rng = np.random.default_rng(5)
    worst = 0.0
    for _ in range(50):
        args = (rng.uniform(-1, 1, 3 * n), rng.uniform(-5, 5, n), 1.2, 1e-4, rng.uniform(0, 2))
        a, b = np.array(called(*args)).ravel(), np.array(inlined(*args)).ravel()
        worst = max(worst, np.abs(a - b).max() / np.abs(b).max())
    assert worst <= CALLED_ODE_TOL, f"called vs inlined ODE: {worst:.2e} relative > {CALLED_ODE_TOL:.0e}"
