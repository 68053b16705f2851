"""The identification regressor: tau_m(p) - tau_m(0) = Y p exactly, for every added-mass model and
drag method, and the delivered torque is the drive model's (drives.rotor_torque) load plus friction."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import codegen
from codegen.description.reader import arm_from_dict
from codegen.model.drives import rotor_torque, coulomb
from codegen.model.regressor import delivered_torque_function, identifiable_entries, regressor
from tests.arms import default_dict, prismatic_dict

LINEARITY_TOL = 1e-12     # |tau(p) - tau(0) - Y p| / max(1, |tau(p) - tau(0)|), per state
STATES = 40
SEED = 21            # each test draws from a generator of its own, seeded with this


def variants():
    for model in ("paper", "kirchhoff"):
        for method in ("closed_form", "slices"):
            d = default_dict()
            d["fluid"] = {**d.get("fluid", {}), "added_mass_model": model}
            d["drag_method"] = method
            yield f"puma3-{model}-{method}", arm_from_dict(d, "puma3")
    d = prismatic_dict()
    d["fluid"] = {"density": 1000.0, "viscosity": 1e-3}
    yield "cartesian4", arm_from_dict(d, "cartesian4")


def random_state(rng, n):
    q, qd, qdd = rng.uniform(-2, 2, n), rng.uniform(-1.5, 1.5, n), rng.uniform(-3, 3, n)
    base = [rng.uniform(-0.5, 0.5, 3) for _ in range(4)]
    return q, qd, qdd, base


@pytest.mark.parametrize("label,arm", list(variants()), ids=lambda v: v if isinstance(v, str) else "")
def test_delivered_torque_is_affine_in_p(label, arm):
    rng = np.random.default_rng(SEED)
    entries = identifiable_entries(arm)
    reg, tau_m = regressor(arm, entries), delivered_torque_function(arm, entries)
    assert reg.size_out("Y") == (arm.n, len(entries))
    worst = 0.0
    for _ in range(STATES):
        q, qd, qdd, base = random_state(rng, arm.n)
        p = rng.uniform(0.0, 3.0, len(entries))
        y, tau0 = (np.array(v) for v in reg(q, qd, qdd, *base))
        delta = np.array(tau_m(q, qd, qdd, *base, p)).ravel() - np.array(tau_m(q, qd, qdd, *base, 0 * p)).ravel()
        assert np.array_equal(tau0.ravel(), np.array(tau_m(q, qd, qdd, *base, 0 * p)).ravel())
        err = np.max(np.abs(delta - y @ p)) / max(1.0, np.max(np.abs(delta)))
        worst = max(worst, err)
    assert worst <= LINEARITY_TOL, f"{label}: tau(p) - tau(0) - Y p off by {worst:.2e} (relative) > {LINEARITY_TOL:.0e}"


def test_delivered_torque_is_the_drive_models_load_plus_friction():
    """At the file's values, tau_m = i_p (k_m I - J x2') for the I and x2' that drive eq. (1) needs to
    carry the load rnea at speed x2 = i_p qd: built here from drives.rotor_torque, not from the regressor."""
    rng = np.random.default_rng(SEED)
    arm = codegen.default_arm()
    entries = identifiable_entries(arm)
    nominal = [e.nominal for e in entries]
    rnea = codegen.inverse_dynamics(arm)
    i_p = np.array([link.drive.i_p for link in arm.links])
    k_m = np.array([link.drive.k_m for link in arm.links])
    x2s, cur = ca.SX.sym("x2", arm.n), ca.SX.sym("I", arm.n)
    friction = ca.Function("f", [x2s, cur], [k_m * cur - rotor_torque(arm, x2s, cur, coulomb(arm, x2s))])
    for _ in range(10):
        q, qd, qdd, base = random_state(rng, arm.n)
        x2 = i_p * qd
        expected = np.array(rnea(q, qd, qdd, *base)).ravel() + i_p * np.array(friction(x2, 0 * x2)).ravel()
        got = np.array(delivered_torque_function(arm, entries)(q, qd, qdd, *base, nominal)).ravel()
        assert np.allclose(got, expected, rtol=1e-13, atol=1e-12), f"delivered torque {got} vs drive model {expected}"


def test_density_and_controller_entries_are_refused():
    arm = codegen.default_arm()
    with pytest.raises(ValueError, match="density"):
        identifiable_entries(arm, ("fluid.density", "drive[0].k_v"))


def test_declared_runtime_entries_are_the_default():
    d = default_dict()
    d["parameters"] = {"runtime": ["drive", "fluid.density"]}
    arm = arm_from_dict(d, "puma3")
    names = [e.name for e in identifiable_entries(arm)]
    assert names == [f"drive[{i}].{f}" for i in range(arm.n) for f in ("k_v", "M_fr")]
