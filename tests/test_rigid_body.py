"""Fluid "none": the symbolic RNEA against Pinocchio (rnea, crba) on seeded random states."""
import numpy as np
import pytest

import codegen
from codegen.description.reader import arm_from_dict

from arms import default_dict, no_fluid, pinocchio_model, prismatic_dict, six_dof_dict

pin = pytest.importorskip("pinocchio")

RNEA_TOL = 1e-10      # N m, absolute, per joint
STATES = 100
ARMS = {"puma3": default_dict, "cartesian4": prismatic_dict, "six": six_dof_dict}


def _random_state(rng, n):
    return rng.uniform(-np.pi, np.pi, n), rng.uniform(-3, 3, n), rng.uniform(-10, 10, n)


@pytest.mark.filterwarnings("ignore:.*triangle inequality")
@pytest.mark.parametrize("name", ARMS)
def test_rnea_matches_pinocchio(name):
    d = no_fluid(ARMS[name]())
    arm = arm_from_dict(d, name)
    tau_f, mass_f = codegen.inverse_dynamics(arm), codegen.mass_matrix(arm)
    model = pinocchio_model(d)
    data = model.createData()
    rng = np.random.default_rng(2026)
    worst_tau = worst_m = 0.0
    for k in range(STATES):
        q, qd, qdd = _random_state(rng, arm.n)
        ours = np.array(tau_f(q=q, qd=qd, qdd=qdd)["tau"]).ravel()
        ref = pin.rnea(model, data, q, qd, qdd)
        err = np.abs(ours - ref).max()
        worst_tau = max(worst_tau, err)
        assert err < RNEA_TOL, f"{name} state {k}: |tau - pin.rnea| = {err:.3e} > {RNEA_TOL:g} (q={q})"
        m = np.array(mass_f(q=q, qd=qd)["M"])
        m_ref = pin.crba(model, data, q)
        m_ref = np.triu(m_ref) + np.triu(m_ref, 1).T
        err_m = np.abs(m - m_ref).max()
        worst_m = max(worst_m, err_m)
        assert err_m < RNEA_TOL, f"{name} state {k}: |M - pin.crba| = {err_m:.3e} > {RNEA_TOL:g}"
        assert np.allclose(m, m.T, rtol=0, atol=1e-14), f"{name} state {k}: M not symmetric"
        assert np.linalg.eigvalsh(m).min() > 0, f"{name} state {k}: M not positive definite"
    print(f"{name}: worst |tau-rnea| {worst_tau:.2e}, worst |M-crba| {worst_m:.2e}")


@pytest.mark.filterwarnings("ignore:.*triangle inequality")
@pytest.mark.parametrize("name", ARMS)
def test_forward_kinematics_matches_pinocchio(name):
    """Checks the standard -> modified DH conversion through the gripper point."""
    d = no_fluid(ARMS[name]())
    arm = arm_from_dict(d, name)
    fk = codegen.gripper_position(arm)
    model = pinocchio_model(d)
    data = model.createData()
    tool = np.array(d["tool"])
    last = d["link"][-1]
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, arm.n)
        pin.forwardKinematics(model, data, q)
        frame = data.oMi[arm.n]
        if d["convention"] == "standard":
            local = pin.SE3(pin.utils.rotate("x", last["alpha"]), np.array([last["a"], 0, 0])).act(tool)
        else:
            local = tool
        ref = frame.act(local)
        ours = np.array(fk(q)).ravel()
        assert np.abs(ours - ref).max() < 1e-12, f"{name}: gripper {ours} != pinocchio {ref}"
