"""Controller settings derived from the arm, its drives, the control period and the load the model
predicts along the reference, for every ``[controller]`` key the file does not give (the rules, their
reasoning and how they were checked: docs/model.md §15, "Derived controller settings"). Explicit
values always win, and a derived value is chosen around the given ones; the built-in arm gives every
value, so nothing is derived for it.

The PID and the filter come from the linearised error loop of each joint under the extended SACD
with the drive's electrical pole a = L/R and the joint's reflected inertia J (1 + rho), rho = M_ii /
(i_p^2 J) along the path (``loop_polynomials``): without observers

    (1 + rho) a s^3 + (1 + rho) s^2 + b k_d s + b k_p          (times s, + b k_i, with an integral)

and with the observers, whose filtered estimate removes the arm's inertia error below 1/tau,

    (1 + rho) a tau s^4 + (1 + rho)(a + tau) s^3 + (1 + b tau k_d) s^2 + b (k_d + tau k_p) s + b k_p

with b = k_g k_m g_a / (R J i_p) (g_a = i_p for pid_angle = "motor", else 1). The gains are one set
for every drive, so every joint and every rho it meets along the path must keep ZETA_MIN damping:

- k_d: the largest such that every joint's SACD loop keeps ZETA_MIN and its fastest pole stays
  below OMEGA_TS / Ts; k_p = PD_ZERO (R/L) k_d; k_i = PID_INTEGRAL k_p.
- tau (s): the shortest at or above the chatter bound g* Ts / (RIPPLE d_max) with which every
  joint's observer loop keeps that damping (the observer's lag-lead then lies below the PID's
  crossover instead of inside it, where it made the loop oscillate).
- g* (rad/s^2) = G_MARGIN d_max: d_max the largest disturbance per rotor inertia the observer has
  to follow (the plant's fluid mismatch along the reference plus the friction step), never below
  FLOOR_SHARE M_fr / J.
- k_obs (1/s): the drive's electrical pole R/L, at most OBS_SHARE d_max / (g* Ts) (in the sliding
  band |e| ~ g* Ts the linear term k e carries that share of the estimate instead of the filter).
- voltage_limit is not derived: none unless given.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..description.settings import DERIVED_KEYS, Setup
from .drives import reference_load_function
from .dynamics import mass_matrix

ZETA_MIN = 0.2          # damping ratio every joint's linearised loop keeps, at every reflected inertia on the path
PD_ZERO = 0.25          # k_p / k_d over R/L: the PD's zero at a quarter of the electrical pole (the paper's 10 / 0.4)
PID_INTEGRAL = 1e-3     # k_i / k_p, 1/s: the paper's ratio (practically a PD)
OMEGA_TS = 0.1          # |pole| Ts at most this: the loop's fastest pole well inside the sampling rate
G_MARGIN = 3.2          # g* / d_max: the sliding condition g* > |d| with margin (the paper's PUMA: 7000 / 2.2e3)
RIPPLE = 0.064          # the filtered chatter g* Ts / tau at most this share of d_max
OBS_SHARE = 0.05        # k_obs g* Ts / d_max at most this: the estimate's share the linear term may carry
TAU_MAX = 2.0           # s, the longest filter the rule proposes
STATIC_SPEED = 1.0      # rad/s at the joint, the speed assumed without a reference or a speed limit
FLOOR_SHARE = 0.2       # without any mismatch g* still follows a 20 % change of the Coulomb friction M_fr
SIGNIFICANT = 2         # derived values are rounded to this many significant digits
RHO_POINTS = 5          # reflected inertias per joint at which the loops are checked (its range on the path)
KD_GRID = np.geomspace(1e-3, 1e3, 241)    # candidate k_d b_max / (R/L)_min: the loop gain of the lightest joint
TAU_GRID = 200                            # candidate filters, log-spaced from the chatter bound to TAU_MAX


def _round(x: float) -> float:
    return float(f"{x:.{SIGNIFICANT - 1}e}")


def _drives(setup: Setup, key: str) -> np.ndarray:
    return np.array([getattr(link.drive, key) for link in setup.arm.links])


def _nominal(arm):
    """The arm with its runtime entries at their nominal values (the rules need numbers, not p)."""
    return replace(arm, runtime=()) if arm.runtime else arm


def reference_loads(setup: Setup, ref) -> tuple[np.ndarray, np.ndarray]:
    """P* along the reference and the part of it the plant's fluid scale changes (drag, added mass
    and inertia: the wet minus the dry arm, less their static difference, buoyancy), N m at the rotor."""
    arm, rest = _nominal(setup.arm), np.zeros_like(ref.q.T)

    def loads(a, moving=True):
        f = reference_load_function(a).map(len(ref.t))
        return np.array(f(ref.q.T, ref.qd.T if moving else rest, ref.qdd.T if moving else rest)).T
    total = loads(arm)
    if not arm.has_fluid:
        return total, np.zeros_like(total)
    dry = replace(arm, fluid=None)
    return total, (total - loads(arm, False)) - (loads(dry) - loads(dry, False))


def disturbance(setup: Setup, ref=None) -> dict:
    """d_max (rad/s^2) and its parts per joint: from the reference's loads and speeds, or without a
    reference from the friction step at the joints' speed limits (else STATIC_SPEED)."""
    sc, j = setup.scenario, _drives(setup, "J")
    k_v, m_fr, i_p = _drives(setup, "k_v"), _drives(setup, "M_fr"), _drives(setup, "i_p")
    if ref is not None:
        _, fluid = reference_loads(setup, ref)
        fluid_part = (sc.plant_fluid_scale - 1.0) * np.abs(fluid).max(axis=0)
        speed = np.abs(ref.qd).max(axis=0) * i_p
        step = sc.friction_step_time <= ref.t[-1]
        source = "the reference"
    else:
        fluid_part = np.zeros(setup.arm.n)
        limits = getattr(setup, "limits", ()) or ()
        speed = np.array([lim.velocity if lim is not None and math.isfinite(lim.velocity) else STATIC_SPEED
                          for lim in (limits or [None] * setup.arm.n)]) * i_p
        step, source = True, "no reference: the friction step at the speed limits"
    friction_part = (sc.friction_step_scale - 1.0) * (k_v * speed + m_fr) if step else np.zeros(setup.arm.n)
    d = (np.abs(fluid_part) + np.abs(friction_part)) / j
    d = np.maximum(d, FLOOR_SHARE * m_fr / j)
    rho = reflected_inertia(setup, ref)
    return {"d_max": float(d.max()), "per_joint": d.tolist(), "friction_step_inside": bool(step), "from": source,
            "rho": rho, "inertia_ratio": float(rho[1].max())}


def reflected_inertia(setup: Setup, ref=None, samples: int = 50) -> np.ndarray:
    """(2, n): per joint the smallest and largest arm inertia at its rotor over the rotor's own,
    rho = M_ii / (i_p^2 J), along the reference (or at postures drawn in the position limits, else
    in [-pi, pi])."""
    arm, zero = _nominal(setup.arm), np.zeros(3)
    if ref is not None:
        qs = ref.q[:: max(1, len(ref.t) // samples)]
    else:
        lo, hi = _position_box(setup)
        qs = np.random.default_rng(0).uniform(lo, hi, (samples, arm.n))
    f = mass_matrix(arm)
    m = np.array([np.diag(np.array(f(q, np.zeros(arm.n), zero, zero, zero, zero))) for q in qs])
    rotor = _drives(setup, "i_p") ** 2 * _drives(setup, "J")
    return np.array([m.min(axis=0), m.max(axis=0)]) / rotor


def inertia_ratio(setup: Setup, ref=None, samples: int = 50) -> float:
    """rho: the largest arm inertia at a rotor over the rotor's own J along the reference."""
    return float(reflected_inertia(setup, ref, samples)[1].max())


def _position_box(setup: Setup) -> tuple[np.ndarray, np.ndarray]:
    """The joints' position limits; without one [-pi, pi] rad, or +- the link's cylinder length for a
    prismatic joint (a stroke about as long as the link)."""
    limits = getattr(setup, "limits", ()) or [None] * setup.arm.n
    open_range = [link.length if link.joint == "prismatic" else math.pi for link in setup.arm.links]
    lo = [lim.lower if lim is not None and math.isfinite(lim.lower) else -r for lim, r in zip(limits, open_range)]
    hi = [lim.upper if lim is not None and math.isfinite(lim.upper) else r for lim, r in zip(limits, open_range)]
    return np.array(lo), np.array(hi)


# -- the linearised error loop ---------------------------------------------------------------

def loop_polynomials(a, b, rho, k_p: float, k_i: float, k_d: float, tau: float | None = None) -> np.ndarray:
    """Characteristic polynomials (rows, highest power first) of the error loop of joints with the
    electrical pole a = L/R (s), the plant gain b (rad/s^2 per V) and the reflected inertia
    ratio rho (arrays of one length): the SACD loop, or with ``tau`` the loop with the observers'
    filtered estimate (module docstring; an integral multiplies by s and adds b k_i (1 + tau s))."""
    a, b, rho = (np.asarray(x, dtype=float) for x in (a, b, rho))
    m = 1.0 + rho
    if tau is None:
        rows = [m * a, m, b * k_d, b * k_p, b * k_i]
    else:
        rows = [m * a * tau, m * (a + tau), 1.0 + b * tau * k_d, b * (k_d + tau * k_p), b * (k_p + tau * k_i), b * k_i]
    return np.array(rows).T


def damping(polys: np.ndarray) -> tuple[float, float]:
    """The smallest damping ratio -Re/|s| of the roots of the polynomials (a real root at 0 counts
    as damped) and the largest root magnitude (1/s)."""
    polys = polys / polys[:, :1]
    d = polys.shape[1] - 1
    companion = np.zeros((len(polys), d, d))
    companion[:, 0, :] = -polys[:, 1:]
    companion[:, np.arange(1, d), np.arange(d - 1)] = 1.0
    roots = np.linalg.eigvals(companion)
    size = np.abs(roots)
    zeta = np.where(size > 0, -roots.real / np.where(size > 0, size, 1.0), 1.0)
    return float(zeta.min()), float(size.max())


def joint_samples(setup: Setup, rho: np.ndarray, pid_angle: str):
    """Per-point arrays (a, b, rho) over every joint and RHO_POINTS inertias in its range on the path."""
    r, l, j, i_p = (_drives(setup, k) for k in ("R", "L", "J", "i_p"))
    g_a = i_p if pid_angle == "motor" else np.ones_like(i_p)
    b = _drives(setup, "k_g") * _drives(setup, "k_m") * g_a / (r * j * i_p)
    shares = np.linspace(0.0, 1.0, RHO_POINTS)
    points = rho[0][:, None] + shares[None, :] * (rho[1] - rho[0])[:, None]
    return np.repeat(l / r, RHO_POINTS), np.repeat(b, RHO_POINTS), points.ravel()


def pid_and_filter(setup: Setup, rho: np.ndarray, tau_min: float, given: dict) -> dict:
    """k_p, k_i, k_d and tau_filter by the damping rule (module docstring), each the file's value
    where ``given`` has it. Also the damping ratios the loops reach (``zeta_sacd``, ``zeta_observer``)."""
    c, ts = setup.controller, setup.controller.control_period
    a, b, rho_points = joint_samples(setup, rho, c.pid_angle)
    omega = float((1.0 / a).min())

    def gains(k_d):
        k_p = given.get("k_p", PD_ZERO * omega * k_d)
        return k_p, given.get("k_i", PID_INTEGRAL * k_p), k_d

    def sacd(k_d):
        zeta, fastest = damping(loop_polynomials(a, b, rho_points, *gains(k_d)))
        return zeta, fastest * ts

    if "k_d" in given:
        k_d = given["k_d"]
    else:
        candidates = KD_GRID * omega / b.max()
        scores = [sacd(k) for k in candidates]
        ok = [k for k, (zeta, speed) in zip(candidates, scores) if zeta >= ZETA_MIN and speed <= OMEGA_TS]
        k_d = max(ok) if ok else candidates[int(np.argmax([zeta for zeta, _ in scores]))]
    k_p, k_i, k_d = gains(k_d)
    zeta_sacd = sacd(k_d)[0]

    def observer(tau):
        return damping(loop_polynomials(a, b, rho_points, k_p, k_i, k_d, tau))[0]
    if "tau_filter" in given:
        tau = given["tau_filter"]
    else:
        target = min(ZETA_MIN, zeta_sacd) - 1e-3       # the observers may not damp the loop below the SACD's own
        taus = np.geomspace(tau_min, max(tau_min, TAU_MAX), TAU_GRID)
        scores = [observer(t) for t in taus]
        ok = [t for t, zeta in zip(taus, scores) if zeta >= target]
        tau = min(ok) if ok else float(taus[int(np.argmax(scores))])
    return {"k_p": k_p, "k_i": k_i, "k_d": k_d, "tau_filter": float(tau), "zeta_sacd": zeta_sacd,
            "zeta_observer": observer(tau)}


def derived_values(setup: Setup, ref=None) -> tuple[dict, dict]:
    """Every derivable setting (rounded, around the file's given values) and how it was found
    (d_max and its source, the reflected inertias, the damping the loops reach)."""
    c = setup.controller
    ts = c.control_period
    dist = disturbance(setup, ref)
    given = {k: getattr(c, k) for k in DERIVED_KEYS if k in c.given}
    g_star = given.get("g_star", _round(G_MARGIN * dist["d_max"]))
    tau_min = max(ts, g_star * ts / (RIPPLE * dist["d_max"]))
    loop = pid_and_filter(setup, dist["rho"], tau_min, given)
    k_obs = min(float((_drives(setup, "R") / _drives(setup, "L")).max()), OBS_SHARE * dist["d_max"] / (g_star * ts))
    values = {"g_star": g_star, "k_obs": k_obs, **{k: loop[k] for k in ("tau_filter", "k_p", "k_i", "k_d")}}
    rounded = {k: _round(v) for k, v in values.items()}
    dist = {**dist, "zeta_sacd": loop["zeta_sacd"], "zeta_observer": loop["zeta_observer"]}
    return rounded, dist


def derive(setup: Setup, ref=None) -> tuple[Setup, dict]:
    """The setup with every [controller] setting the file did not give derived (kept in its
    ``derived_controller``); returns it and the derived values (empty when the file gave all)."""
    c = setup.controller
    missing = [k for k in DERIVED_KEYS if k not in c.given]
    if not missing:
        return setup, {}
    values, dist = derived_values(setup, ref)
    chosen = {k: values[k] for k in missing}
    controller = replace(c, **chosen)
    if controller.tau_filter < controller.control_period:
        controller = replace(controller, tau_filter=controller.control_period)
    derived = {**chosen, "d_max_rad_s2": _round(dist["d_max"]), "inertia_ratio": _round(dist["inertia_ratio"]),
               "zeta": _round(min(dist["zeta_sacd"], dist["zeta_observer"])), "from": dist["from"]}
    return replace(setup, controller=controller, derived_controller=derived), derived


NOTES = ("from", "d_max_rad_s2", "inertia_ratio", "zeta")


def describe(derived: dict) -> str:
    """One line for the commands: the derived settings, or nothing."""
    if not derived:
        return ""
    parts = [f"{k} = {v}" for k, v in derived.items() if k not in NOTES]
    return (f"derived controller settings ({derived['from']}: d_max = {derived['d_max_rad_s2']:g} rad/s^2, "
            f"rho = {derived['inertia_ratio']:g}, damping >= {derived.get('zeta', 0):g}): " + ", ".join(parts))
