"""Excitation trajectories: a finite Fourier series per joint whose coefficients make the identified
coefficients' variances small, within the joint limits and speeds.

``q_i(t) = c_i + sum_k [a_ik / (w k) sin(w k t) - b_ik / (w k) cos(w k t)]``, w = 2 pi / T over the
duration T (one period: the motion ends where it starts). ``a_i1`` and ``b_i1`` are eliminated so that
the speed and the acceleration are zero at t = 0 and T (at rest, as the run's reference starts), and
``c_i`` puts q(0) on the joint's centre. Position, speed and acceleration are linear in the free
coefficients x, so the limits are linear inequality constraints on a sample grid.

The objective is the mean, over the columns that random states show independent, of
``log [(E^T E)^-1]_kk`` with E the regressor on the grid, each column times its entry's file value:
the log variance of each estimate relative to its value per unit torque noise, what ``identify``
judges (a standard error above 5 % of the estimate is not identifiable). Unlike the condition number
of the column-scaled regressor it rewards amplitude (more torque, less variance) as well as
independent columns. scipy.optimize.minimize (SLSQP) minimises it from a few seeded starts, each to
convergence or MAX_ITER iterations (a budget of iterations, the same on every machine); the best
result is kept.

What the design identifies must not hang on the last bits of a BLAS. Coulomb friction's sign(x2)
makes the regressor jump wherever a sample's motor speed crosses zero, and SLSQP's path over such
jumps went to another local optimum under another OpenBLAS kernel; the design's regressor has
tanh(x2 / COULOMB_WIDTH) instead (the width: the motor speed below which ``identify`` leaves rows
out), and the gradient is a central difference of relative step FD_STEP (rounding reaches it as
eps / FD_STEP, not eps / sqrt(eps)). tests/test_identification.py runs the excitation under two
forced OpenBLAS kernels and checks that the same entries are identified.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.linalg import qr
from scipy.optimize import minimize

from ..description.settings import Setup
from ..model.regressor import identifiable_entries, regressor
from .estimate import MIN_MOTOR_SPEED

HARMONICS = 5
DEFAULT_RANGE = {"revolute": 1.0, "prismatic": 0.1}     # rad | m either side of the centre, no limit given
DEFAULT_SPEED = {"revolute": 1.0, "prismatic": 0.2}     # rad/s | m/s, no limit given
LIMIT_SHARE = 0.85        # of the range and speed the series may use (the run's interpolation overshoots)
GRID = 120                # samples of one period for the objective and the constraints
STARTS = 3
MAX_ITER = 100            # SLSQP iterations per start at most (the budget; starts converge in about 15-30)
FTOL = 1e-6               # SLSQP's convergence: change of the objective (a log variance) per iteration
FD_STEP = 1e-4            # relative step of the objective's central-difference gradient
COULOMB_WIDTH = MIN_MOTOR_SPEED   # rad/s of motor speed: the design's Coulomb law tanh(x2 / this)
WAYPOINT_PERIOD = 0.02    # s, spacing of the written waypoints
EFFECT_TOL = 1e-4         # relative torque (and QR pivot) of a column the objective keeps


@dataclass(frozen=True)
class Excitation:
    duration: float
    centre: np.ndarray        # (n,)
    a: np.ndarray             # (n, HARMONICS)
    b: np.ndarray
    condition: float          # of the column-scaled regressor over the kept columns, on the grid
    columns: tuple[str, ...]  # the entries those columns are

    def evaluate(self, t):
        """q, qd, qdd at times t: each (len(t), n)."""
        w = 2 * np.pi / self.duration
        k = np.arange(1, self.a.shape[1] + 1)
        wt = w * np.outer(t, k)                                   # (K, H)
        s, c = np.sin(wt), np.cos(wt)
        q = self.centre + (s / (w * k)) @ self.a.T - (c / (w * k)) @ self.b.T + np.sum(self.b / (w * k), axis=1)
        return q, c @ self.a.T + s @ self.b.T, (w * k * (-s)) @ self.a.T + (w * k * c) @ self.b.T


def bounds(setup: Setup):
    """(centre, half range, speed) per joint: the declared limits, else DEFAULT_RANGE / DEFAULT_SPEED."""
    centre, half, speed = [], [], []
    for i, link in enumerate(setup.arm.links):
        lim = setup.limits[i] if setup.limits else None
        lo, hi = (lim.lower, lim.upper) if lim is not None else (-np.inf, np.inf)
        if np.isfinite(lo) and np.isfinite(hi):
            centre.append(0.5 * (lo + hi))
            half.append(0.5 * (hi - lo))
        else:
            centre.append(0.0 if not np.isfinite(lo) and not np.isfinite(hi) else
                          (lo + DEFAULT_RANGE[link.joint] if np.isfinite(lo) else hi - DEFAULT_RANGE[link.joint]))
            half.append(DEFAULT_RANGE[link.joint])
        v = lim.velocity if lim is not None else np.inf
        speed.append(v if np.isfinite(v) else DEFAULT_SPEED[link.joint])
    return np.array(centre), LIMIT_SHARE * np.array(half), LIMIT_SHARE * np.array(speed)


def _full(x, n):
    """Free coefficients (k >= 2) -> a, b (n, H) with the rest conditions on a_1, b_1."""
    h = HARMONICS
    a2, b2 = x[:n * (h - 1)].reshape(n, h - 1), x[n * (h - 1):].reshape(n, h - 1)
    k = np.arange(2, h + 1)
    return (np.column_stack([-a2.sum(axis=1), a2]), np.column_stack([-(b2 * k).sum(axis=1), b2]))


def _independent_columns(reg, entries, n, rng) -> np.ndarray:
    """Columns that random states show independent and of some effect: pivoted QR of the columns
    scaled by their torque at the file's values (a linear drag column, non-zero only below the
    Reynolds switch speed of a few mm/s, has next to none and is left out)."""
    states, m = 60, len(entries)
    q, qd, qdd = rng.uniform(-2, 2, (n, states)), rng.uniform(-1, 1, (n, states)), rng.uniform(-3, 3, (n, states))
    z = np.zeros((3, states))
    y = np.array(reg.map(states)(q, qd, qdd, z, z, z, z)[0]).reshape(n, states, m).transpose(1, 0, 2).reshape(-1, m)
    effect = y * np.maximum(np.abs([e.nominal for e in entries]), 1e-300)
    norms = np.linalg.norm(effect, axis=0)
    live = np.flatnonzero(norms > EFFECT_TOL * norms.max())
    _, r, piv = qr(effect[:, live], mode="economic", pivoting=True)
    d = np.abs(np.diag(r))
    return np.sort(live[piv[d > EFFECT_TOL * d[0]]])


def smooth_sign(x2):
    """The design's Coulomb law of the motor speed x2 (rad/s): tanh(x2 / COULOMB_WIDTH)."""
    return ca.tanh(x2 / COULOMB_WIDTH)


def _basis(duration: float, n: int):
    """q - centre, qd, qdd on the grid per free coefficient: (3, GRID n, m_free), rows sample-major."""
    t = np.linspace(0.0, duration, GRID, endpoint=False)
    unit = np.eye(2 * n * (HARMONICS - 1))
    rows = [Excitation(duration, np.zeros(n), *_full(e, n), np.nan, ()).evaluate(t) for e in unit]
    return np.stack([np.stack([r[j].ravel() for r in rows], axis=-1) for j in range(3)])


def _on_grid(mapped, centre, basis, x):
    """The regressor on the grid at coefficients x: (GRID n, entries), rows sample-major."""
    n = len(centre)
    q, qd, qdd = ((b @ x).reshape(GRID, n).T for b in basis)
    z = np.zeros((3, GRID))
    y = np.array(mapped(q + centre[:, None], qd, qdd, z, z, z, z)[0])     # (n, GRID entries)
    return y.reshape(n, GRID, -1).transpose(1, 0, 2).reshape(GRID * n, -1)


def log_variances(y, scale) -> np.ndarray:
    """log [(E^T E)^-1]_kk of E = y scale: each estimate's variance relative to its value squared,
    per unit torque noise (inf for a column the others determine)."""
    _, s, vt = np.linalg.svd(y * scale, full_matrices=False)
    with np.errstate(divide="ignore"):
        return np.log(((vt / s[:, None]) ** 2).sum(axis=0))


def _condition(y) -> float:
    s = np.linalg.svd(y / np.maximum(np.linalg.norm(y, axis=0), 1e-300), compute_uv=False)
    return float(s[0] / max(s[-1], 1e-300))


def excite(setup: Setup, duration: float, seed: int = 0, starts: int = STARTS,
           iterations: int = MAX_ITER) -> Excitation:
    """The Fourier series of ``duration`` s (one period) with the smallest mean log variance found
    from ``starts`` seeded starts of at most ``iterations`` SLSQP iterations each."""
    arm = setup.arm
    n, entries = arm.n, identifiable_entries(arm)
    design = regressor(arm, entries, sign=smooth_sign)
    rng = np.random.default_rng(seed)
    cols = _independent_columns(design, entries, n, rng)
    scale = np.array([abs(entries[k].nominal) for k in cols])      # non-zero: a zero one has no effect
    centre, half, speed = bounds(setup)
    basis, mapped = _basis(duration, n), design.map(GRID)
    lin = np.concatenate([basis[0] / np.tile(half, GRID)[:, None], basis[1] / np.tile(speed, GRID)[:, None]])
    cons = [{"type": "ineq", "fun": lambda x: 1.0 - lin @ x, "jac": lambda x: -lin},
            {"type": "ineq", "fun": lambda x: 1.0 + lin @ x, "jac": lambda x: lin}]

    def objective(x):
        return float(np.mean(log_variances(_on_grid(mapped, centre, basis, x)[:, cols], scale)))
    found = []
    for _ in range(starts):
        x0 = rng.normal(size=lin.shape[1])
        x0 *= 0.5 / np.abs(lin @ x0).max()      # inside the limits, at half of them
        x = minimize(objective, x0, jac="3-point", method="SLSQP", constraints=cons,
                     options={"maxiter": iterations, "ftol": FTOL, "finite_diff_rel_step": FD_STEP}).x
        x = x / max(1.0, np.abs(lin @ x).max())  # SLSQP may end a hair outside a limit: back on it
        found.append((objective(x), x))
    x = min(found, key=lambda f: f[0])[1]
    y = _on_grid(regressor(arm, entries).map(GRID), centre, basis, x)[:, cols]
    return Excitation(duration, centre, *_full(x, n), _condition(y), tuple(entries[k].name for k in cols))


def trajectory_text(setup: Setup, ex: Excitation) -> str:
    """A ``--trajectory`` file (kind = "joint") sampling the series every WAYPOINT_PERIOD (rounded to
    the control period), ending at rest at T."""
    ts = setup.controller.control_period
    step = max(1, int(round(WAYPOINT_PERIOD / ts))) * ts
    count = int(round(ex.duration / step))
    t = np.arange(count + 1) * (ex.duration / count)
    t = np.round(t / ts) * ts
    q, _, _ = ex.evaluate(t)
    rows = ",\n             ".join("[" + ", ".join(repr(float(v)) for v in (tk, *qk)) + "]" for tk, qk in zip(t, q))
    return (f"# Excitation trajectory of {setup.arm.name} (python -m codegen excite): a {HARMONICS}-harmonic Fourier "
            f"series per joint over {ex.duration:g} s,\n# condition number {ex.condition:.4g} of the column-scaled "
            f"regressor over {len(ex.columns)} independent entries.\n"
            f"kind = \"joint\"\nwaypoints = [{rows}]\n")
