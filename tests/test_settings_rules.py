"""The rules that derive the controller settings (codegen/model/settings_rules.py, docs/model.md §15):
their linear loop model against an independent state-space model, the damping they keep, explicit
values winning, the reflected inertia moving the gains the way the physics says, and the seam of
runtime parameters with derived settings (issue 30)."""
import copy
import math

import numpy as np
import pytest

from codegen.description.reader import setup_from_dict
from codegen.model import settings_rules as rules
from codegen.simulation.derived import derive_for

from arms import default_dict, prismatic_dict, to_toml

ROOTS_TOL = 1e-6          # relative: roots of the polynomials against the state-space eigenvalues
J, I_P = 1e-4, 100.0      # kg m^2, -: a rotor and gear for the state-space model (only b enters the loop)


def state_space(a, b, rho, k_p, k_i, k_d, tau=None) -> np.ndarray:
    """The linearised error loop of one joint built from its equations, not from the polynomials:
    y = q - q_d, w = integral of y, T the torque deviation (first-order lag a behind the command),
    J (1 + rho) i_p y'' = T, and with observers the filtered estimate d_hat' = (d - d_hat) / tau of
    the inertia error d = -rho i_p y'', which the SACD feeds back as -J d_hat."""
    gain = b * J * I_P                                  # k_g k_m / R, N m per V
    m = J * (1.0 + rho) * I_P
    # x = [y, y', w, T, d_hat]; command T_cmd = gain (-k_p y - k_i w - k_d y') - J d_hat
    a_mat = np.zeros((5, 5))
    a_mat[0, 1] = 1.0
    a_mat[1, 3] = 1.0 / m
    a_mat[2, 0] = 1.0
    a_mat[3] = np.array([-gain * k_p, -gain * k_d, -gain * k_i, -1.0, -J if tau else 0.0]) / a
    if tau:
        a_mat[4, 3] = -rho * I_P / m / tau
        a_mat[4, 4] = -1.0 / tau
    keep = [0, 1, 2, 3, 4] if tau else [0, 1, 2, 3]
    return np.linalg.eigvals(a_mat[np.ix_(keep, keep)])


@pytest.mark.parametrize("tau", [None, 0.005, 0.05])
@pytest.mark.parametrize("rho", [0.0, 0.4, 4.7, 24.0])
def test_the_loop_polynomials_are_the_state_space_model(rho, tau):
    a, b, k_p, k_i, k_d = 0.01, 350.0, 25.0, 0.025, 1.0
    poly = rules.loop_polynomials([a], [b], [rho], k_p, k_i, k_d, tau)[0]
    roots = np.sort_complex(np.roots(poly))
    eig = np.sort_complex(state_space(a, b, rho, k_p, k_i, k_d, tau))
    assert np.allclose(roots, eig, rtol=ROOTS_TOL, atol=ROOTS_TOL), f"rho {rho}, tau {tau}: {roots} vs {eig}"


def test_damping_is_the_smallest_damping_ratio_of_numpys_roots():
    rng = np.random.default_rng(30)
    polys = np.abs(rng.normal(size=(20, 5))) + 0.1
    zeta, fastest = rules.damping(polys)
    roots = np.concatenate([np.roots(p) for p in polys])
    assert zeta == pytest.approx(float((-roots.real / np.abs(roots)).min()), rel=1e-9)
    assert fastest == pytest.approx(float(np.abs(roots).max()), rel=1e-9)


def test_the_papers_settings_on_the_puma_fail_the_observer_loop_the_rules_pass_it():
    """What the rule is for: with the paper's gains and its 5 ms filter the observer loop of the PUMA's
    heaviest joint (rho 4.7 on the paper's path) has a growing mode; the derived settings keep ZETA_MIN
    on every joint and every reflected inertia of the path."""
    puma = default_dict()
    paper = rules.loop_polynomials([0.01], [350.0], [4.7], 10.0, 0.01, 0.4, 5e-3)
    assert rules.damping(paper)[0] < 0, "the paper's settings: expected an unstable observer loop at rho 4.7"
    del puma["controller"]
    setup = derive_for(setup_from_dict(puma))
    c, rho = setup.controller, rules.reflected_inertia(setup, _paper_path(setup))
    a, b, points = rules.joint_samples(setup, rho, c.pid_angle)
    for tau in (None, c.tau_filter):
        zeta = rules.damping(rules.loop_polynomials(a, b, points, c.k_p, c.k_i, c.k_d, tau))[0]
        # 5 % for the rounding of the settings to two digits
        assert zeta >= 0.95 * rules.ZETA_MIN, f"tau {tau}: the derived settings {setup.derived_controller} damp {zeta:.3f}"


def _paper_path(setup):
    from codegen.simulation.trajectory import reference
    return reference(setup)


def test_a_heavier_arm_gets_stiffer_gains_and_a_slower_filter():
    """PID on the reflected inertia: the PUMA (its settings removed) with every link 4 x heavier (inertia
    too) -> larger k_p, k_d (its lightest joint, rho 0.3, sets them: more torque per radian for the same
    loop) and a longer filter (the heaviest joint's observer lag-lead moved below the crossover)."""
    light = default_dict()
    del light["controller"]
    heavy = copy.deepcopy(light)
    for link in heavy["link"]:
        link["mass"] *= 4.0
        link["inertia"] = (np.array(link["inertia"], dtype=float) * 4.0).tolist()
    derived = [derive_for(setup_from_dict(d)).controller for d in (light, heavy)]
    assert derived[1].k_d > derived[0].k_d and derived[1].k_p > derived[0].k_p, derived
    assert derived[1].tau_filter > derived[0].tau_filter, derived


def test_explicit_values_win_and_the_rest_is_derived_around_them():
    d = prismatic_dict()
    d["controller"] = {"k_p": 60.0, "tau_filter": 0.1}
    given = derive_for(setup_from_dict(d))
    free = derive_for(setup_from_dict(prismatic_dict()))
    assert given.controller.k_p == 60.0 and given.controller.tau_filter == 0.1
    assert "k_p" not in given.derived_controller and "tau_filter" not in given.derived_controller
    assert {"g_star", "k_obs", "k_i", "k_d"} <= set(given.derived_controller)
    assert given.controller.k_i == pytest.approx(rules.PID_INTEGRAL * 60.0), "k_i follows the given k_p"
    assert given.controller.k_d != free.controller.k_d, "k_d is chosen for the given k_p, not the derived one"


@pytest.mark.parametrize("arm", ["puma3", "cartesian4"])
def test_runtime_fluid_and_drive_without_a_controller_section_generate(arm, tmp_path, capsys):
    """The seam (issue 30): runtime parameters and derived settings together. generate exited 1 with
    CasADi's 'Incorrect number of inputs' (the rules called NAME_mass_matrix / reference_load without
    p); the rules see the nominal coefficients, so they derive what the baked arm derives."""
    from codegen.commands.cli import main
    d = default_dict() if arm == "puma3" else prismatic_dict()
    d.pop("controller", None)
    baked = derive_for(setup_from_dict(copy.deepcopy(d))).derived_controller
    d["parameters"] = {"runtime": ["fluid", "drive"]}
    path = tmp_path / f"{arm}.toml"
    path.write_text(to_toml(d))
    assert derive_for(setup_from_dict(copy.deepcopy(d))).derived_controller == baked
    code = main(["generate", str(path), "--out", str(tmp_path / "gen")])
    out = capsys.readouterr()
    assert code == 0, out.err
    assert "derived controller settings" in out.out and (tmp_path / "gen" / f"{d['name']}.c").is_file()
    assert "Incorrect number of inputs" not in out.err


def test_derived_values_are_rounded_and_finite():
    setup = derive_for(setup_from_dict(prismatic_dict()))
    for key in ("g_star", "k_obs", "tau_filter", "k_p", "k_i", "k_d"):
        value = getattr(setup.controller, key)
        assert math.isfinite(value) and value > 0 and float(f"{value:.1e}") == value, (key, value)
