"""Fluid terms against closed forms, identities of the full underwater model, finiteness."""
import copy
import math

import numpy as np
import pytest

import codegen
from codegen.description.reader import arm_from_dict
from codegen.model.fluid import threshold_speed
from codegen.perf.drag_accuracy import (CASES, float_c_moments, link_constants, moment_function, random_state,
                                        reference_moments, wrench_error)

from arms import default_dict

pytestmark = pytest.mark.filterwarnings("ignore:.*triangle inequality")

RHO, ETA = 998.0, 1.0e-3
R, L = 0.05, 0.5
CLOSED_FORM_TOL = 1e-12   # relative, for cases the midpoint sum integrates exactly
IDENTITY_TOL = 1e-10      # N m
CONVERGED_TOL = 1e-3      # relative change of total drag between N = 40 and N = 80
DRAG_REL_TOL = 1e-6       # closed-form drag wrench vs the converged integral, relative (issue 12's goal)
DRAG_FLOAT_TOL = 1e-5     # the same in single precision (float C): ~100 eps_float
SLICES_200_TOL = 1e-4     # midpoint N = 200 vs closed form on the default arm, relative


def rod(slices=10, re_threshold=1e3, drag_method="slices", **link_extra):
    """One massless cylinder on a z-axis revolute joint, lying along x from the joint."""
    link = dict(joint="revolute", mass=0.0, com=[L / 2, 0, 0], inertia=[0, 0, 0], radius=R,
                length=L, axis=[1, 0, 0])
    link.update(link_extra)
    return arm_from_dict(dict(name="rod", convention="modified", gravity=[0, 0, 0], slices=slices,
                              drag_method=drag_method, fluid=dict(density=RHO, viscosity=ETA, re_threshold=re_threshold),
                              link=[link]), "rod")


def spin_torque(arm, omega):
    return float(codegen.inverse_dynamics(arm)(q=[0.3], qd=[omega], qdd=[0])["tau"])


# regime -> (omega, rod options, closed form, midpoint factor 1 - c / N^2)
REGIMES = {
    # quadratic everywhere (threshold ~0): tau -> 1/2 rho Cd (2r) |w| w l^4 / 4; midpoint sum of s^3
    "quadratic": (-2.0, dict(re_threshold=1e-9), lambda w: 0.5 * RHO * 1.1 * 2 * R * abs(w) * w * L ** 4 / 4, 0.5),
    # linear everywhere (threshold huge): tau -> k eta w l^3 / 3; midpoint sum of s^2
    "linear": (0.7, dict(re_threshold=1e12, fluid=dict(k_transverse=550.0)),
               lambda w: 550.0 * ETA * w * L ** 3 / 3, 0.25),
}


@pytest.mark.parametrize("regime", REGIMES)
def test_drag_converges_to_closed_form_at_second_order(regime):
    omega, options, closed_form, c = REGIMES[regime]
    exact = closed_form(omega)
    sizes = (2, 4, 8, 16, 32)
    errors = []
    for n in sizes:
        tau = spin_torque(rod(n, **options), omega)
        errors.append(abs(tau - exact) / abs(exact))
        assert abs(tau - exact * (1 - c / n ** 2)) < CLOSED_FORM_TOL * abs(exact), f"{regime}, N={n}: tau={tau}"
    order = -np.polyfit(np.log(sizes), np.log(errors), 1)[0]
    print(f"{regime} drag: relative errors {['%.2e' % e for e in errors]}, order {order:.3f}")
    assert 1.95 < order < 2.05, f"{regime} drag convergence order {order:.3f}, expected 2"


@pytest.mark.parametrize("regime", REGIMES)
def test_closed_form_drag_is_exact_on_a_spinning_rod(regime):
    omega, options, closed_form, _ = REGIMES[regime]
    tau = spin_torque(rod(drag_method="closed_form", **options), omega)
    assert tau == pytest.approx(closed_form(omega), rel=CLOSED_FORM_TOL), f"{regime}: tau = {tau}"


@pytest.mark.parametrize("case", CASES)
def test_closed_form_drag_against_converged_integral(case):
    """Random link states of each kind (zero crossing inside the link, both regimes and the switch
    inside it, tiny and huge rotation): the closed form's force and moment against an independent
    split composite Gauss-Legendre integral."""
    length, v_switch, c_lin, c_quad = link_constants()
    closed = moment_function("closed_form", length, v_switch, c_lin, c_quad)
    rng = np.random.default_rng(CASES.index(case))
    worst = 0.0
    for _ in range(100):
        u, b, w = random_state(rng, case, length, v_switch)
        a = np.array(closed(u @ u, u @ b, b @ b, u @ w)).ravel()
        worst = max(worst, wrench_error(a, reference_moments(u, b, length, v_switch, c_lin, c_quad), u, b))
    assert worst <= DRAG_REL_TOL, f"{case}: closed-form drag wrench off by {worst:.2e} (relative) > {DRAG_REL_TOL:.0e}"


def test_closed_form_drag_in_single_precision(tmp_path):
    """The generated float C of the closed form stays accurate in single precision in every case,
    including the rotations where its two formulas meet (the antiderivatives alone lose digits like
    eps / (l|b|/|u|)^2 there)."""
    length, v_switch, c_lin, c_quad = link_constants()
    moments = float_c_moments(moment_function("closed_form", length, v_switch, c_lin, c_quad), tmp_path)
    worst = {}
    for case in CASES:
        rng = np.random.default_rng(10 + CASES.index(case))
        errors = []
        for _ in range(100):
            u, b, w = random_state(rng, case, length, v_switch)
            a = moments(u @ u, u @ b, b @ b, u @ w)
            errors.append(wrench_error(a, reference_moments(u, b, length, v_switch, c_lin, c_quad), u, b))
        worst[case] = max(errors)
    bad = {c: f"{e:.2e}" for c, e in worst.items() if not e <= DRAG_FLOAT_TOL}
    assert not bad, f"float closed-form drag wrench off by more than {DRAG_FLOAT_TOL:.0e} (relative): {bad}"


def test_drag_method_slices_is_selectable_and_close():
    """The paper's midpoint slices stay selectable; at N = 200 they agree with the closed form to
    the midpoint rule's accuracy."""
    d = default_dict()
    arms = {m: arm_from_dict({**d, "drag_method": m, "slices": 200}, "puma3") for m in ("slices", "closed_form")}
    q, qd = np.array([0.3, -0.4, 0.9]), np.array([1.2, -2.0, 2.5])
    h = {m: np.array(codegen.bias(a)(q=q, qd=qd)["h"] - codegen.bias(a)(q=q, qd=np.zeros(3))["h"]).ravel()
         for m, a in arms.items()}
    rel = np.abs(h["slices"] - h["closed_form"]).max() / np.abs(h["closed_form"]).max()
    assert 0 < rel < SLICES_200_TOL, f"slices N=200 vs closed form: drag torques differ by {rel:.2e}"


def test_drag_opposes_motion_and_grows_with_speed():
    taus = [spin_torque(rod(10), w) for w in (0.5, 1.0, 2.0, 4.0)]
    assert all(t > 0 for t in taus) and all(b > a for a, b in zip(taus, taus[1:])), taus
    assert spin_torque(rod(10), -1.0) == pytest.approx(-spin_torque(rod(10), 1.0), rel=1e-15)


def test_spin_moment_closed_form():
    """A cylinder spinning about its own axis: only the spin moment k_spin eta r w (k = 4 pi r l)."""
    arm = rod(10, axis=[0, 0, 1], com=[0, 0, L / 2])
    omega = 3.0
    exact = 4 * math.pi * R * L * ETA * R * omega
    assert spin_torque(arm, omega) == pytest.approx(exact, rel=CLOSED_FORM_TOL)


def test_added_mass_torque_closed_form():
    """Strip theory: rho pi r^2 int_0^l s^2 ds qdd = rho pi r^2 l^3 / 3 qdd (added mass at l/2 plus
    added inertia rho pi r^2 l^3 / 12), at zero speed so no drag."""
    qdd = 1.7
    tau = float(codegen.inverse_dynamics(rod(10))(q=[0.2], qd=[0], qdd=[qdd])["tau"])
    exact = RHO * math.pi * R ** 2 * L ** 3 / 3 * qdd
    assert tau == pytest.approx(exact, rel=CLOSED_FORM_TOL)


def test_total_drag_independent_of_slices_for_large_n():
    rng = np.random.default_rng(11)
    base = default_dict()
    worst = 0.0
    for _ in range(20):
        q, qd = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-3, 3, 3)
        drag = {}
        for n in (40, 80):
            d = copy.deepcopy(base)
            d["slices"], d["drag_method"] = n, "slices"
            arm = arm_from_dict(d, "puma3")
            h = codegen.bias(arm)(q=q, qd=qd)["h"]
            h_still = codegen.bias(arm)(q=q, qd=np.zeros(3))["h"]  # gravity+buoyancy only
            drag[n] = np.array(h - h_still).ravel()
        rel = np.abs(drag[40] - drag[80]).max() / np.abs(drag[80]).max()
        worst = max(worst, rel)
    print(f"worst relative change of drag torque N=40 -> 80: {worst:.2e}")
    assert worst < CONVERGED_TOL, f"total drag changes by {worst:.2e} between N=40 and N=80"


def test_mass_matrix_times_qdd_plus_bias_is_tau_underwater():
    d = default_dict()
    d["link"][1]["fluid"] = {"k_a": 0.01}   # velocity-dependent added-mass centre as well
    arm = arm_from_dict(d, "puma3")
    tau_f, m_f, h_f = codegen.inverse_dynamics(arm), codegen.mass_matrix(arm), codegen.bias(arm)
    rng = np.random.default_rng(5)
    for k in range(100):
        q, qd, qdd = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-3, 3, 3), rng.uniform(-10, 10, 3)
        veh = {name: rng.uniform(-0.5, 0.5, 3) for name in ("v0", "w0", "dw0", "a0")}
        tau = np.array(tau_f(q=q, qd=qd, qdd=qdd, **veh)["tau"]).ravel()
        m = np.array(m_f(q=q, qd=qd, **veh)["M"])
        h = np.array(h_f(q=q, qd=qd, **veh)["h"]).ravel()
        err = np.abs(m @ qdd + h - tau).max()
        assert err < IDENTITY_TOL, f"state {k}: |M qdd + h - tau| = {err:.3e}"
        assert np.linalg.eigvalsh(0.5 * (m + m.T)).min() > 0, f"state {k}: M not positive definite"


def test_neutral_buoyancy_with_coincident_centres_has_no_gravity():
    d = default_dict()
    for link in d["link"]:
        link["volume"] = link["mass"] / d["fluid"]["density"]
        link["cob"] = link["com"]
    arm = arm_from_dict(d, "neutral")
    f = codegen.inverse_dynamics(arm)
    rng = np.random.default_rng(9)
    for _ in range(20):
        tau = np.array(f(q=rng.uniform(-np.pi, np.pi, 3), qd=np.zeros(3), qdd=np.zeros(3))["tau"]).ravel()
        assert np.abs(tau).max() < IDENTITY_TOL, f"neutral arm at rest: tau = {tau}"
    # and the ordinary arm does feel gravity there (the test could fail)
    g_tau = codegen.inverse_dynamics(codegen.default_arm())(q=[0, 0.3, 0.2], qd=np.zeros(3), qdd=np.zeros(3))
    assert np.abs(np.array(g_tau["tau"])).max() > 1.0


def test_density_zero_equals_no_fluid_exactly():
    d = default_dict()
    d0 = copy.deepcopy(d)
    d0["fluid"]["density"] = 0.0
    none = codegen.inverse_dynamics(codegen.without_fluid(arm_from_dict(d, "a")))
    zero = codegen.inverse_dynamics(arm_from_dict(d0, "a"))
    rng = np.random.default_rng(1)
    for _ in range(10):
        args = dict(q=rng.normal(size=3), qd=rng.normal(size=3), qdd=rng.normal(size=3))
        assert np.array_equal(np.array(none(**args)["tau"]), np.array(zero(**args)["tau"]))


def _all_outputs(arm, q, qd):
    tau = codegen.inverse_dynamics(arm)(q=q, qd=qd, qdd=np.ones(arm.n))["tau"]
    m = codegen.mass_matrix(arm)(q=q, qd=qd)["M"]
    h = codegen.bias(arm)(q=q, qd=qd)["h"]
    qdd = codegen.forward_dynamics(arm)(q=q, qd=qd, tau=np.ones(arm.n))["qdd"]
    return [np.array(x) for x in (tau, m, h, qdd)]


def test_outputs_finite_at_zero_velocity():
    arm = codegen.default_arm()
    for q in (np.zeros(3), np.array([0.1, -0.4, 1.2])):
        for out in _all_outputs(arm, q, np.zeros(3)):
            assert np.all(np.isfinite(out)), out


def test_outputs_finite_exactly_at_reynolds_threshold():
    arm = rod(4)
    v_switch = threshold_speed(arm.fluid, 2 * R)
    dh = L / 4
    for j in range(4):
        omega = v_switch / ((j + 0.5) * dh)   # slice j at the threshold speed
        for out in _all_outputs(arm, np.array([0.2]), np.array([omega])):
            assert np.all(np.isfinite(out)), (j, out)
    # the default arm with an axial speed exactly at its threshold: link 3 along the base z axis
    arm = codegen.default_arm()
    for out in _all_outputs(arm, np.zeros(3), np.array([0.0, threshold_speed(arm.fluid, arm.links[2].length), 0.0])):
        assert np.all(np.isfinite(out)), out
