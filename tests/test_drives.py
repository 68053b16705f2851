"""Drive laws: observer convergence (and the printed signs' divergence), SACD vs eq. (5)."""
import math

import numpy as np
import pytest

import codegen
from codegen.model.drives import drive_model, observer_function, sacd_function

pytestmark = pytest.mark.filterwarnings("ignore:.*triangle inequality")

DT = 1e-5                 # s, drive simulation step (10 per control period)
OBS_TOL = 0.10            # |d_hat - LPF(d)| / max|d| after the settling time
SETTLE = 0.05             # s, observer + filter settling (10 filter time constants)


@pytest.fixture(scope="module")
def setup():
    return codegen.default_setup()


def _drive(setup):
    return setup.arm.links[0].drive


def _drive_rates(drive, x2, cur, u, load):
    """Eq. (1) for joint 0, through the model's own drive function (the one the observer and the
    plant use): x2' (rad/s^2), I' (A/s)."""
    x2_dot, cur_dot = drive(np.full(3, x2), np.full(3, cur), np.full(3, u), np.full(3, load))
    return float(x2_dot[0]), float(cur_dot[0])


def _simulate_observed_drive(setup, disturbance, duration=0.4, signs="convergent"):
    """One drive in open loop (u a slow sinusoid), a known computed load P*, an injected d(t);
    the observer sees x2 and I each control period. Returns t, d, d_hat, P_hat (joint 0)."""
    c = setup.controller
    obs = observer_function(setup.arm, c, signs)
    drive = drive_model(setup.arm)
    p_star = 0.05
    x2, cur = 0.0, 0.0
    x2_hat, d_f = np.zeros(3), np.zeros(3)
    per = int(round(c.control_period / DT))
    out = []
    for k in range(int(duration / c.control_period)):
        t = k * c.control_period
        x2_hat, d_f, p_hat = (np.array(v).ravel() for v in obs(
            np.full(3, x2), np.full(3, cur), np.full(3, p_star), x2_hat, d_f))
        out.append((t, disturbance(t), d_f[0], p_hat[0], x2 - x2_hat[0]))
        for j in range(per):
            tt = t + j * DT
            u = 0.3 + 0.2 * math.sin(2 * math.pi * 2 * tt)
            x2_dot, cur_dot = _drive_rates(drive, x2, cur, u, p_star)
            x2, cur = x2 + DT * (x2_dot + disturbance(tt)), cur + DT * cur_dot
    return np.array(out).T


def _lowpass(t, d, tau):
    """The ideal estimate: d through the observer's first-order filter."""
    a = 1 - math.exp(-(t[1] - t[0]) / tau)
    y = np.zeros_like(d)
    for k in range(1, len(d)):
        y[k] = y[k - 1] + a * (d[k - 1] - y[k - 1])
    return y


@pytest.mark.parametrize("kind", ["step", "sinusoid"])
def test_observer_tracks_injected_disturbance(setup, kind):
    g_star = setup.controller.g_star
    amp = 0.4 * g_star
    disturbance = ((lambda t: amp if t >= 0.1 else 0.0) if kind == "step"
                   else (lambda t: amp * math.sin(2 * math.pi * 3 * t)))
    t, d, d_hat, p_hat, e = _simulate_observed_drive(setup, disturbance)
    ideal = _lowpass(t, d, setup.controller.tau_filter)
    window = t >= (0.1 + SETTLE if kind == "step" else SETTLE)
    err = np.abs(d_hat - ideal)[window].max() / amp
    print(f"{kind}: max |d_hat - LPF(d)| / |d| = {err:.3f}, max |e| = {np.abs(e[window]).max():.3f} rad/s")
    assert err < OBS_TOL, f"observer estimate off by {err:.3f} of |d| (> {OBS_TOL}) for a {kind}"
    # the residual torque estimate is the injected torque J d with the sign of an extra load,
    # P_hat ~ -J LPF(d), compared with the torque that was injected (not with d_hat)
    j = _drive(setup).J
    err_p = np.abs(p_hat + j * ideal)[window].max() / (j * amp)
    assert err_p < OBS_TOL, f"P_hat departs from -J LPF(d) by {err_p:.3f} of J |d| (> {OBS_TOL}) for a {kind}"
    if kind == "step":
        late = t >= 0.3
        assert np.sign(np.mean(p_hat[late])) == -np.sign(amp), "P_hat must oppose d (extra load > 0)"


def test_printed_observer_signs_diverge(setup):
    amp = 0.4 * setup.controller.g_star
    t, d, d_hat, _, e = _simulate_observed_drive(setup, lambda t: amp if t >= 0.1 else 0.0, duration=0.2,
                                                 signs="printed")
    window = t >= 0.15
    err = np.abs(d_hat - d)[window].min() / amp
    print(f"printed signs: min |d_hat - d| / |d| = {err:.2f}, |e| at the end {abs(e[-1]):.3g} rad/s")
    assert abs(e[-1]) > 100.0, "with the printed signs the speed error should run away"
    assert err > 0.5, "with the printed signs the estimate should not track d"


def _simulate_sacd_drive(setup, l_scale, duration=0.3, use_sacd=True, with_l_term=False):
    """A nominal drive under the SACD (6), no PID: u = sacd(u_hat, x2, P*), P* exact. Returns t and
    x2 of the drive, and x2 of eq. (5)'s reference model driven by the same u_hat; with_l_term adds
    to eq. (5) the term L (k_v x2' + P*') that eq. (6) drops by assuming L/R << 1."""
    dr = _drive(setup)
    sacd = sacd_function(setup.arm)
    L = dr.L * l_scale
    x2 = cur = 0.5          # start moving, so that the hard sign friction does not chatter
    cur = (dr.k_v * x2 + dr.M_fr + 0.05) / dr.k_m
    y, ydot = x2, 0.0      # eq. (5): u_hat k_g k_m = L J y'' + J R y' + k_w k_m y
    u_hat0 = dr.k_w * x2 / dr.k_g
    per = int(round(setup.controller.control_period / DT))
    rows = []
    for k in range(int(duration / setup.controller.control_period)):
        t = k * setup.controller.control_period
        u_hat = u_hat0 + 0.2 * (1 - math.cos(2 * math.pi * 5 * t))
        p_star = 0.05 + 0.02 * math.sin(2 * math.pi * 2 * t)
        u = float(np.array(sacd(np.full(3, u_hat), np.full(3, x2), np.full(3, p_star), np.zeros(3),
                                np.zeros(3), 0.0)).ravel()[0]) if use_sacd else u_hat
        rows.append((t, x2, y))
        for j in range(per):
            load = 0.05 + 0.02 * math.sin(2 * math.pi * 2 * (t + j * DT))
            x2_dot = (dr.k_m * cur - dr.k_v * x2 - dr.M_fr * np.sign(x2) - load) / dr.J
            cur_dot = (dr.k_g * u - dr.k_w * x2 - dr.R * cur) / L
            dropped = L * (dr.k_v * ydot + 0.02 * 2 * math.pi * 2 * math.cos(2 * math.pi * 2 * (t + j * DT)))
            y_ddot = (u_hat * dr.k_g * dr.k_m - dr.J * dr.R * ydot - dr.k_w * dr.k_m * y
                      - with_l_term * dropped) / (L * dr.J)
            x2, cur = x2 + DT * x2_dot, cur + DT * cur_dot
            y, ydot = y + DT * ydot, ydot + DT * y_ddot
    return np.array(rows).T


SACD_TOL = 0.01    # relative: drive under SACD vs the model it should follow


def test_sacd_makes_drive_follow_eq5_when_l_is_small(setup):
    """L/R = 1e-5 s: eq. (6)'s simplification is exact in the limit, the drive follows eq. (5)."""
    t, x2, y = _simulate_sacd_drive(setup, 1e-3)
    rel = np.abs(x2 - y).max() / np.abs(y).max()
    print(f"L/1000: max |x2 - x2_eq5| / max|x2_eq5| = {rel:.4f}")
    assert rel < SACD_TOL, f"drive under SACD departs from eq. (5) by {rel:.4f} (> {SACD_TOL})"


def test_sacd_with_paper_inductance_departs_only_by_the_dropped_term(setup):
    """Paper L (L/R = 0.01 s): the drive follows eq. (5) plus exactly the dropped L (k_v x2' + P*'),
    and the dropped term is what separates it from eq. (5) alone."""
    t, x2, y = _simulate_sacd_drive(setup, 1.0)
    plain = np.abs(x2 - y).max() / np.abs(y).max()
    t, x2, y = _simulate_sacd_drive(setup, 1.0, with_l_term=True)
    rel = np.abs(x2 - y).max() / np.abs(y).max()
    print(f"paper L: vs eq. (5) {plain:.4f}; vs eq. (5) + dropped L term {rel:.5f}")
    assert rel < SACD_TOL, f"drive departs from eq. (5) + L term by {rel:.4f} (> {SACD_TOL})"
    assert plain > 10 * rel, (f"with the paper's L the drive should depart from eq. (5) alone ({plain:.4f}) "
                              f"far more than from eq. (5) + the dropped term ({rel:.5f})")


def test_without_sacd_the_drive_does_not_follow_eq5(setup):
    """Control: the same u_hat straight into the drive (no SACD) misses eq. (5) by far."""
    _, x2, y = _simulate_sacd_drive(setup, 1e-3)
    with_sacd = np.abs(x2 - y).max() / np.abs(y).max()
    _, x2, y = _simulate_sacd_drive(setup, 1e-3, use_sacd=False)
    rel = np.abs(x2 - y).max() / np.abs(y).max()
    print(f"no SACD: max |x2 - x2_eq5| / max|x2_eq5| = {rel:.3f}")
    assert rel > 50 * with_sacd, f"without SACD {rel:.3f} vs with {with_sacd:.4f}"
