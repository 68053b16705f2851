"""Fitting the rig to recorded trials: what a floating vehicle's attitude tells of its restoring terms,
rotational damping, added rotational inertia and the clock offset between the joint log and the vehicle's
sensors (``python -m codegen identify-rig``, docs/hang-mode.md "Fitting the rig").

Three steps, each on what determines it best:

1. **Net buoyancy from the heave drift.** A free vehicle whose weight and buoyancy differ rises or sinks at
   the speed where its heave damping balances the difference: ``B - W = D_l,z v + D_q,z |v| v`` (the arm's
   mean vertical reaction is its static weight in water, in ``W``). The motion capture's mean vertical
   speed per trial gives the vehicle's ``buoyancy``; only this product with the heave damping is determined
   (the trials start already drifting), so the damping keeps the file's value.
2. **Centre of buoyancy from the attitude at rest (equation error).** With the arm still, the vehicle's
   angular acceleration is zero at the attitude the IMU records; the model's angular acceleration there is
   affine in ``cb`` (buoyancy fixed by step 1, the centre of gravity as described): one linear least-squares
   over every rest window (baselines, before each move, after it). Only the first moment ``B cb - W cg`` is
   determined, so ``cg`` keeps the file's value; the horizontal components also absorb the IMU's mounting
   offset (a constant attitude: collinear with them).
3. **Simulation error on the moves.** The trials are replayed with the fast form of the model
   (``model.passive.frozen_response_ode``: the arm's exact affine reaction along the log) and the score's
   residual (roll and pitch changes against motion capture, SCORE_PRE-mean removed) is minimised by
   ``scipy.optimize.least_squares`` (trust region, bounds) over SIM_PARAMETERS: the restoring stiffness
   through ``cb_z``, the roll and pitch added inertia and damping, and the clock offset (which shifts the
   measured times, so it costs no new simulation). The changes of attitude are what the moves excite; the
   absolute trim (step 2) barely enters them.

Identifiability is reported as ``identify`` does: the column-scaled Jacobian's singular values, the
parameters it cannot tell apart (correlation above MAX_CORRELATION), standard errors from it with the
residual's variance and its autocorrelation (an effective number of independent samples); a parameter
whose standard error exceeds MAX_REL_SE of its value keeps the file's value and the others are refitted.
A fit that does not converge, or lands on a vehicle with a non-positive restoring stiffness, a
non-positive-definite mass matrix or no positive buoyancy, is refused (``RigFitError``).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import casadi as ca
import numpy as np
from scipy.optimize import least_squares

from ..description.settings import Setup
from ..model import vehicle as vm
from ..model.passive import (AFFINE_SIZE, attitude_quaternion, frozen_response_ode, parametric_response_ode,
                             reaction_affine, rk4_step)
from ..simulation.prescribed import smoothed
from .rig_data import SCORE_PRE, TrialData

FIT_STEP = 0.04          # s, the fit's RK4 step (against 5 ms: < 0.02 deg on the development trials)
FIT_SAMPLE = 0.05        # s, residual samples of motion capture used by the fit (it records ~100 Hz)
HEAVE_SKIP = 1.0         # s, left out at the start of a trial's heave speed (the replay starts at rest)
REST_SPEED = 0.01        # rad/s | m/s: joints slower than this over a window count as still
REST_WINDOW = 1.0        # s, the shortest rest window of the static fit
MAX_REL_SE = 0.5         # a simulation parameter whose standard error exceeds this share of its value keeps the file's
MAX_CORRELATION = 0.95   # |correlation| of two estimates above which the trials do not tell them apart
MAX_NFEV = 60            # least_squares evaluations (each 1 + the parameters' simulations with a 2-point Jacobian)


class RigFitError(RuntimeError):
    """The fit did not converge or landed on a non-physical or unstable vehicle: nothing is written."""


@dataclass(frozen=True)
class RigParameter:
    name: str            # as written in the sidecar: vehicle.FIELD[index] or log.time_offset
    unit: str
    lower: float
    upper: float
    scale: float         # a typical magnitude (the optimiser's variable is value / scale)


SIM_PARAMETERS = (
    RigParameter("vehicle.cb[2]", "m", -0.5, 0.5, 0.01),
    RigParameter("vehicle.added_mass[3][3]", "kg m^2", 0.0, 20.0, 0.1),
    RigParameter("vehicle.added_mass[4][4]", "kg m^2", 0.0, 20.0, 0.1),
    RigParameter("vehicle.linear_damping[3]", "N m s/rad", 0.0, 100.0, 0.1),
    RigParameter("vehicle.linear_damping[4]", "N m s/rad", 0.0, 100.0, 0.1),
    RigParameter("vehicle.quadratic_damping[3]", "N m s^2/rad^2", 0.0, 1000.0, 1.0),
    RigParameter("vehicle.quadratic_damping[4]", "N m s^2/rad^2", 0.0, 1000.0, 1.0),
    RigParameter("log.time_offset", "s", -2.0, 2.0, 0.1),
)
OFFSET = len(SIM_PARAMETERS) - 1     # the clock offset's index (it shifts times, it is not in the vehicle)


@dataclass(frozen=True)
class Estimate:
    name: str
    unit: str
    prior: float            # the file's value
    value: float            # written (the prior when not identifiable)
    std_error: float        # nan when not estimated
    identifiable: bool
    note: str = ""          # why not, or what it is collinear with


@dataclass(frozen=True)
class RigFit:
    estimates: tuple[Estimate, ...]
    singular_values: tuple[float, ...]     # of the column-scaled Jacobian of step 3
    correlation: tuple[tuple[float, ...], ...]
    residual_rms_deg: float
    nfev: int
    heave: dict                            # per-trial drift speeds and the net buoyancy
    rest: dict                             # the rest windows and the static fit's residual
    trials: tuple[str, ...]                # fitted (moving) trials
    vehicle: object                        # the fitted description.vehicle.Vehicle
    time_offset: float                     # s, the [log] time_offset to write


# -- parameters onto a vehicle (numbers or CasADi symbols) ---------------------------------------

def _set(vehicle, name: str, value):
    """The vehicle with one field entry ``name`` (``vehicle.cb[2]``, ``vehicle.added_mass[3][3]``) set."""
    field, *index = name.removeprefix("vehicle.").replace("]", "").split("[")
    index = [int(i) for i in index]
    old = getattr(vehicle, field)
    sym = isinstance(value, (ca.SX, ca.MX)) or isinstance(old, (ca.SX, ca.MX))
    if sym:
        m = ca.SX(ca.DM(np.array(old, dtype=float))) if not isinstance(old, (ca.SX, ca.MX)) else old
        m = ca.SX(m)
        m[tuple(index) if len(index) == 2 else index[0]] = value
        return replace(vehicle, **{field: m})
    arr = np.array(old, dtype=float)
    arr[tuple(index)] = value
    new = tuple(tuple(float(x) for x in r) for r in arr) if arr.ndim == 2 else tuple(float(x) for x in arr)
    return replace(vehicle, **{field: new})


def with_values(vehicle, names, values):
    for name, value in zip(names, values):
        if name.startswith("vehicle."):
            vehicle = _set(vehicle, name, value)
    return vehicle


def _get(vehicle, name: str) -> float:
    field, *index = name.removeprefix("vehicle.").replace("]", "").split("[")
    return float(np.array(getattr(vehicle, field), dtype=float)[tuple(int(i) for i in index)])


def priors(setup: Setup) -> np.ndarray:
    return np.array([setup.log.time_offset if p.name == "log.time_offset" else _get(setup.vehicle, p.name)
                     for p in SIM_PARAMETERS])


# -- step 1: net buoyancy from the heave drift -----------------------------------------------------

def heave_buoyancy(setup: Setup, trials: list[TrialData]) -> dict:
    """The vehicle's ``buoyancy`` (N) that makes its steady heave speed the recorded mean one (motion
    capture's vertical position, where it tracks)."""
    veh, arm = setup.vehicle, setup.arm
    rho = arm.fluid.density if arm.fluid else 0.0
    arm_wet = sum(l.mass for l in arm.links) * vm.G - rho * vm.G * sum(l.volume for l in arm.links)
    lin, quad = veh.linear_damping[2], veh.quadratic_damping[2]
    speeds = {}
    for tr in trials:
        if tr.mocap is None or tr.mocap.z is None:
            continue
        t = tr.mocap.t
        keep = tr.mocap_valid & (t >= t[0] + HEAVE_SKIP)
        if keep.sum() > 10:
            speeds[tr.name] = float(np.polyfit(t[keep], tr.mocap.z[keep], 1)[0])
    if not speeds:
        return {"speeds_m_s": {}, "buoyancy_N": veh.buoyancy, "std_error_N": float("nan"),
                "note": "no vertical position recorded: the file's buoyancy kept"}
    v = np.array(list(speeds.values()))
    net = lin * v + quad * np.abs(v) * v                 # N: buoyancy minus weight, per trial
    weight = veh.dry_mass() * vm.G + arm_wet
    others = veh.total_buoyancy() - veh.buoyancy
    b = float(np.mean(net) + weight - others)
    se = float(np.std(net, ddof=1) / np.sqrt(len(net))) if len(net) > 1 else float("nan")
    return {"speeds_m_s": speeds, "net_buoyancy_N": float(np.mean(net)), "buoyancy_N": b, "std_error_N": se,
            "note": "only the product with the heave damping is determined (steady drift): "
                    f"linear {lin:g} N s/m, quadratic {quad:g} N s^2/m^2 kept"}


# -- step 2: centre of buoyancy from the attitude at rest (equation error) ----------------------------

def rest_windows(tr: TrialData, motion) -> list[tuple[float, float]]:
    """Spans (s) of at least REST_WINDOW where every joint is slower than REST_SPEED."""
    if tr.imu is None:
        return []
    t = tr.imu.t[(tr.imu.t >= tr.joints.t[0]) & (tr.imu.t <= tr.joints.t[-1])]
    if len(t) < 3:
        return []
    _, qd, _ = motion(t)
    still = np.all(np.abs(qd) < REST_SPEED, axis=0)
    spans, start = [], None
    for k, s in enumerate(np.append(still, False)):
        if s and start is None:
            start = k
        elif not s and start is not None:
            if t[k - 1] - t[start] >= REST_WINDOW:
                spans.append((float(t[start]), float(t[k - 1])))
            start = None
    return spans


def static_cb(setup: Setup, vehicle, affine: ca.Function, rests: list) -> tuple[np.ndarray, dict]:
    """cb (m) from ``rests`` [(q, roll, pitch)]: the model's angular acceleration at rest is affine in cb."""
    cb = ca.SX.sym("cb", 3)
    veh = replace(vehicle, cb=cb)
    ode = frozen_response_ode(veh, cb)
    rows, rhs = [], []
    for q, roll, pitch in rests:
        a = np.concatenate([np.array(x).ravel() for x in affine(q, np.zeros_like(q), np.zeros_like(q))])
        s = np.concatenate([np.zeros(3), attitude_quaternion(roll, pitch), np.zeros(6)])
        dnu = ode(s, a, cb)[1][3:5]
        jac = ca.Function("j", [cb], [ca.jacobian(dnu, cb), dnu])
        j, at0 = (np.array(x) for x in jac(np.zeros(3)))
        rows.append(j)
        rhs.append(-at0.ravel())
    a, b = np.vstack(rows), np.concatenate(rhs)
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    res = a @ sol - b
    return sol, {"windows": len(rests), "residual_rms_rad_s2": float(np.sqrt(np.mean(res ** 2))),
                 "singular_values": np.linalg.svd(a / np.linalg.norm(a, axis=0), compute_uv=False).tolist()}


# -- step 3: simulation error on the moves ----------------------------------------------------------

class Replays:
    """The moving trials' replays on a FIT_STEP grid and their residual against the reference: with the fast
    model (``full=False``: the arm's reaction affine along the log, model.passive.frozen_response_ode) or the
    full one (``full=True``: model.passive.parametric_response_ode, what the replay runs)."""

    def __init__(self, setup: Setup, trials: list[TrialData], affine: ca.Function, motions: dict, full: bool = False):
        self.setup, self.full = setup, full
        self.trials = [tr for tr in trials if tr.start_time is not None and tr.reference]
        theta = ca.SX.sym("theta", OFFSET)
        veh = with_values(setup.vehicle, [p.name for p in SIM_PARAMETERS[:OFFSET]], [theta[k] for k in range(OFFSET)])
        n = setup.arm.n
        self.ode = parametric_response_ode(setup, veh, theta) if full else frozen_response_ode(veh, theta)
        width = 3 * n if full else AFFINE_SIZE
        self.balance = _balance(self.ode, width, n if full else None)
        step = rk4_step(self.ode, FIT_STEP, width, (OFFSET,))
        self.runs = []
        for tr in self.trials:
            grid = np.arange(tr.joints.t[0], tr.joints.t[-1], FIT_STEP)
            stage = (lambda t: np.vstack(motions[tr.name](t))) if full else (lambda t: _affine_at(affine, motions[tr.name], t))
            u = np.vstack([stage(grid + c) for c in (0.0, 0.5 * FIT_STEP, FIT_STEP)])
            ref, valid = tr.reference, tr.mocap_valid if tr.mocap is not None else np.ones(len(tr.reference.t), bool)
            window = valid & (ref.t >= tr.start_time) & (ref.t <= grid[-1])
            pick = np.flatnonzero(window)
            pick = pick[np.unique(np.floor((ref.t[pick] - ref.t[pick[0]]) / FIT_SAMPLE), return_index=True)[1]]
            pre = valid & (ref.t >= tr.start_time - SCORE_PRE) & (ref.t < tr.start_time)
            measured = np.column_stack([ref.roll, ref.pitch])
            rest = u[:n, 0] if full else _affine_at(affine, lambda t: (np.vstack(motions[tr.name](t)[0]),
                                                                       np.zeros((n, 1)), np.zeros((n, 1))),
                                                     grid[:1])[:, 0]
            self.runs.append(dict(grid=grid, u=u, sim=step.mapaccum(len(grid)), t=ref.t[pick], pre=ref.t[pre],
                                  meas=measured[pick] - measured[pre].mean(axis=0), rest=rest))

    def trim(self, rest, theta) -> np.ndarray:
        """The state at rest at the model's trim for the arm at rest as at the log's start (Newton)."""
        x = np.zeros(2)
        for _ in range(50):
            g, j = (np.array(v) for v in self.balance(x, rest, theta))
            dx = -np.linalg.solve(j, g.ravel())
            x = x + dx
            if np.abs(dx).max() < 1e-12:
                break
        return np.concatenate([np.zeros(3), attitude_quaternion(*x), np.zeros(6)])

    def attitude(self, run: dict, theta) -> np.ndarray:
        """(K, 2) roll and pitch (rad) on the run's grid."""
        s0 = self.trim(run["rest"], theta)
        x = np.hstack([s0[:, None], np.array(run["sim"](s0, run["u"], theta)[0])[:, :-1]])
        w, qx, qy, qz = x[3:7]
        return np.column_stack([np.arctan2(2 * (w * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy)),
                                np.arcsin(np.clip(2 * (w * qy - qz * qx), -1.0, 1.0))])

    def residual(self, values: np.ndarray, per_trial: bool = False):
        theta, delta = values[:OFFSET], values[OFFSET] - self.setup.log.time_offset
        out = []
        for run in self.runs:
            att = self.attitude(run, theta)
            at = lambda times: np.column_stack([np.interp(times - delta, run["grid"], att[:, k]) for k in range(2)])
            out.append((at(run["t"]) - at(run["pre"]).mean(axis=0) - run["meas"]).ravel())
        return out if per_trial else np.concatenate(out)


def _balance(ode: ca.Function, width: int, n: int | None) -> ca.Function:
    """(roll, pitch; rest, theta) -> (roll and pitch angular accelerations at rest, their Jacobian): zero at the
    trim; the Jacobian's eigenvalues are negative where the trim is stable. ``rest``: the affine reaction
    of the still arm (fast model), or its joint positions (full model: speeds and accelerations zero, as
    constants, so that no drag term's derivative at zero speed enters)."""
    rp, theta = ca.SX.sym("rp", 2), ca.SX.sym("theta", ode.size1_in(2))
    rest = ca.SX.sym("rest", n if n is not None else width)
    u = ca.vertcat(rest, ca.DM.zeros(2 * n)) if n is not None else rest
    s = ca.vertcat(ca.DM.zeros(3), attitude_quaternion(rp[0], rp[1]), ca.DM.zeros(6))
    g = ode(s, u, theta)[1][3:5]
    return ca.Function("balance", [rp, rest, theta], [g, ca.jacobian(g, rp)])


def _affine_at(affine: ca.Function, motion, times) -> np.ndarray:
    q, qd, qdd = motion(times)
    w0, b, c = affine.map(len(times))(q, qd, qdd)
    return np.vstack([np.array(w0), np.array(b), np.array(c)])


def _uncertainty(j: np.ndarray, res: np.ndarray, scales: np.ndarray, lengths: list):
    """(standard errors, correlation, singular values) from the Jacobian in scaled variables (columns:
    the free parameters, ``scales`` theirs); the residual's lag-1 autocorrelation per trial gives the
    effective number of independent samples."""
    norms = np.linalg.norm(j, axis=0)
    sv = np.linalg.svd(j / np.where(norms > 0, norms, 1.0), compute_uv=False)
    rho, start = [], 0
    for n in lengths:
        r = res[start:start + n].reshape(-1, 2)
        for k in range(2):
            x = r[:, k] - r[:, k].mean()
            rho.append(float(np.dot(x[1:], x[:-1]) / max(np.dot(x, x), 1e-300)))
        start += n
    rho1 = float(np.clip(np.mean(rho), 0.0, 0.99))
    n_eff = len(res) * (1 - rho1) / (1 + rho1)
    s2 = float(np.sum(res ** 2)) / max(1.0, n_eff - j.shape[1])
    cov = np.linalg.pinv(j.T @ j) * s2 * len(res) / max(n_eff, 1.0)
    se = np.sqrt(np.maximum(np.diag(cov), 0.0)) * scales
    d = np.sqrt(np.maximum(np.diag(cov), 1e-300))
    return se, cov / np.outer(d, d), sv


def fit_rig(setup: Setup, trials: list[TrialData], progress=print) -> RigFit:
    """Steps 1-3 of the module docstring on ``trials``."""
    affine = reaction_affine(setup)
    motions = {tr.name: smoothed(tr.joints.t, tr.joints.q) for tr in trials}
    given = priors(setup)                       # the file's values, as reported
    heave = heave_buoyancy(setup, trials)
    vehicle = replace(setup.vehicle, buoyancy=heave["buoyancy_N"])
    progress(f"net buoyancy from the heave drift of {len(heave['speeds_m_s'])} trials: buoyancy {vehicle.buoyancy:.3f} N")
    rests = []
    for tr in trials:
        for lo, hi in rest_windows(tr, motions[tr.name]):
            k = (tr.imu.t >= lo) & (tr.imu.t <= hi)
            rests.append((motions[tr.name](np.array([0.5 * (lo + hi)]))[0][:, 0],
                          float(tr.imu.roll[k].mean()), float(tr.imu.pitch[k].mean())))
    rest = {"windows": 0}
    if len(rests) >= 2:
        cb, rest = static_cb(setup, vehicle, affine, rests)
        vehicle = replace(vehicle, cb=tuple(float(x) for x in cb))
        progress(f"centre of buoyancy from {len(rests)} rest windows (IMU attitude): {np.round(cb, 5).tolist()} m")
    setup = replace(setup, vehicle=vehicle)
    fast = Replays(setup, trials, affine, motions)
    if not fast.runs:
        raise RigFitError("no trial with a start_time and motion capture or an IMU to fit the moves to")
    start = priors(setup)                       # the file's, cb_z from the static fit: kept where not identifiable
    stage = _Stage(start, progress)
    values, free = stage.fit(fast, start.copy(), list(range(len(SIM_PARAMETERS))), "fast model")
    full = Replays(setup, trials, affine, motions, full=True)
    values, free = stage.fit(full, values, free, "full model")
    estimates = _estimates(given, values, free, stage.se, stage.corr)
    fitted = with_values(setup.vehicle, [p.name for p in SIM_PARAMETERS[:OFFSET]], values[:OFFSET])
    _check_physical(fitted, full, values)
    rms = float(np.degrees(np.sqrt(np.mean(stage.sol.fun ** 2))))
    progress(f"simulation-error fit on {len(full.runs)} trials: residual RMS {rms:.3f} deg")
    return RigFit(estimates, tuple(float(s) for s in stage.sv), tuple(tuple(float(x) for x in r) for r in stage.corr),
                  rms, stage.nfev, heave, rest, tuple(tr.name for tr in full.trials), fitted, float(values[OFFSET]))


class _Stage:
    """Bounded least squares over the free parameters, refitted without the unidentifiable ones until none is
    left; keeps the last fit's solution, standard errors, correlation and singular values."""

    def __init__(self, prior, progress):
        self.prior, self.progress, self.nfev = prior, progress, 0
        self.scales = np.array([p.scale for p in SIM_PARAMETERS])
        self.lower = np.array([p.lower for p in SIM_PARAMETERS])
        self.upper = np.array([p.upper for p in SIM_PARAMETERS])

    def fit(self, replays: "Replays", values, free, label: str):
        while True:
            self.sol = _least_squares(replays, values, free, self.scales, self.lower, self.upper)
            self.nfev += int(self.sol.nfev)
            values[free] = self.sol.x * self.scales[free]
            lengths = [2 * len(r["t"]) for r in replays.runs]
            self.se, self.corr, self.sv = _uncertainty(self.sol.jac, self.sol.fun, self.scales[free], lengths)
            weak = [free[k] for k in range(len(free))
                    if self.se[k] > MAX_REL_SE * max(abs(values[free[k]]), SIM_PARAMETERS[free[k]].scale)]
            if not weak:
                return values, free
            if len(weak) == len(free):
                raise RigFitError("the trials determine none of " + ", ".join(SIM_PARAMETERS[k].name for k in free) +
                                  f" (every standard error above {MAX_REL_SE:.0%} of its value): record trials that "
                                  "move the arm further or faster")
            values[weak] = self.prior[weak]
            self.progress(f"{label}: not identifiable from these trials (standard error > {MAX_REL_SE:.0%} of the "
                          f"value): {', '.join(SIM_PARAMETERS[k].name for k in weak)}; refitting the rest")
            free = [k for k in free if k not in weak]


def _least_squares(replays: Replays, values, free, scales, lower, upper):
    """The bounded trust-region fit of the ``free`` parameters (the others at ``values``)."""
    def fun(x):
        v = values.copy()
        v[free] = x * scales[free]
        return replays.residual(v)
    x0 = np.clip(values, lower, upper)[free] / scales[free]
    sol = least_squares(fun, x0, bounds=(lower[free] / scales[free], upper[free] / scales[free]),
                        diff_step=1e-4, max_nfev=MAX_NFEV, x_scale=1.0)
    if sol.status <= 0:
        raise RigFitError(f"the simulation-error fit did not converge in {sol.nfev} evaluations: {sol.message}")
    return sol


def _estimates(given, values, free, se, corr) -> tuple[Estimate, ...]:
    out = []
    for k, p in enumerate(SIM_PARAMETERS):
        if k not in free:
            kept = "the file's value" if values[k] == given[k] else "the attitude-at-rest estimate"
            out.append(Estimate(p.name, p.unit, float(given[k]), float(values[k]), float("nan"), False,
                                f"not identifiable from these trials (standard error above {MAX_REL_SE:.0%} of the "
                                f"value): {kept} kept"))
            continue
        j = free.index(k)
        partners = [SIM_PARAMETERS[free[i]].name for i in range(len(free)) if i != j and abs(corr[j, i]) > MAX_CORRELATION]
        note = ("at its bound" if values[k] in (p.lower, p.upper) else "") + \
               (f"; correlated above {MAX_CORRELATION} with {', '.join(partners)}" if partners else "")
        out.append(Estimate(p.name, p.unit, float(given[k]), float(values[k]), float(se[j]), True, note.lstrip("; ")))
    return tuple(out)


def _check_physical(vehicle, replays: Replays, values) -> None:
    """A positive-definite mass matrix, positive buoyancy, a stable trim (restoring stiffness > 0)."""
    m = vm.mass_matrix(vehicle)
    if np.linalg.eigvalsh(0.5 * (m + m.T)).min() <= 0:
        raise RigFitError("the fitted vehicle's mass matrix M_RB + M_A is not positive definite")
    if vehicle.buoyancy <= 0:
        raise RigFitError(f"the fitted buoyancy {vehicle.buoyancy:.4g} N is not positive")
    theta = values[:OFFSET]
    for run, tr in zip(replays.runs, replays.trials):
        s0 = replays.trim(run["rest"], theta)
        stiff = np.array(replays.balance(vm.rpy_of(s0[3:7])[:2], run["rest"], theta)[1])
        if np.linalg.eigvals(stiff).real.max() >= 0:
            raise RigFitError(f"trial {tr.name}: the fitted vehicle's trim is not stable (the restoring moment does "
                              "not grow against roll and pitch): its centre of buoyancy is not above its centre of mass")
