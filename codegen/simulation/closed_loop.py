"""The closed loop in Python: the reference the C harness is checked against.

Per control period k (t_k = k Ts): sample the plant (q, x2 = i_p qd, I), run ``controller_step``
(with ``load_from = "table"``: ``controller_law`` with row k's P* from a table that
``reference_load`` made before the loop), log the row, then advance the plant ``plant_substeps`` integrator steps with the voltage held (the
plant without payload terms while the payload is zero). The
friction step multiplies k_v and M_fr from the first period with t_k >= friction_step_time.
The plant starts at rest on the reference's first point, with the current that holds it there;
the controller state starts at zero. The same CasADi functions are exported to C, and the C
harness (c_harness/loop.c, behind harness.c and the campaign library) does exactly this, so the two agree step by step.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..columns import log_columns, log_layout   # noqa: F401 (log_columns: callers import it from here)
from ..description.parameters import controller_vector, plant_entries, plant_vector
from ..description.settings import Controller, Setup
from ..model.drives import MODES, controller_law, controller_step, reference_load_function
from ..model.dynamics import gripper_position
from ..model.plant import holding_current, measure, plant_step
from .faults import NONE, Faults, Rng, quantize
from .trajectory import Reference


@dataclass(frozen=True)
class Run:
    """One controller configuration of the paper's experiment."""
    name: str
    mode: tuple[float, float, float]    # (sacd, observer, extended) flags
    label: str


RUNS = (
    Run("pid", MODES["pid"], "PID only"),
    Run("sacd", MODES["sacd"], "SACD (6), P* only"),
    Run("sacd_observer", MODES["sacd_observer"], "SACD (6) + observers"),
    Run("extended_observer", MODES["extended_observer"], "extended SACD + observers"),
)


class Buffered:
    """A CasADi function evaluated in place on preallocated numpy arrays (CasADi's buffer API:
    the same evaluation, a fifth of the call overhead of ``f(*args)``)."""

    def __init__(self, f: ca.Function):
        self.inputs = [np.zeros(f.nnz_in(i)) for i in range(f.n_in())]
        self.outputs = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
        self._buf, self._trigger = f.buffer()
        for i, a in enumerate(self.inputs):
            self._buf.set_arg(i, memoryview(a))
        for i, r in enumerate(self.outputs):
            self._buf.set_res(i, memoryview(r))

    def __call__(self, *args):
        for dst, src in zip(self.inputs, args):
            dst[:] = src
        self._trigger()
        return self.outputs


@dataclass(frozen=True)
class LoopFunctions:
    measure: ca.Function
    controller: ca.Function
    plant: ca.Function
    gripper: ca.Function
    plant_unloaded: ca.Function     # plant without the payload terms, used while the payload is 0
    law: ca.Function | None = None             # controller_law and reference_load: load_from = "table"
    reference_load: ca.Function | None = None

    @staticmethod
    def of(setup: Setup) -> "LoopFunctions":
        arm, c = setup.arm, setup.controller
        table = (controller_law(arm, c), reference_load_function(arm, c)) if c.load_from == "table" else (None, None)
        plant = plant_entries(setup)
        return LoopFunctions(measure(arm), controller_step(arm, c), plant_step(arm, setup.scenario, entries=plant),
                             gripper_position(arm), plant_step(arm, setup.scenario, with_payload=False, entries=plant),
                             *table)


def takes_p(f: ca.Function) -> bool:
    """Whether a function's last input is the runtime parameter vector p."""
    return f.n_in() > 0 and f.name_in()[-1] == "p"


def with_p(f: ca.Function, p) -> tuple:
    """``(p,)`` for a function that takes it, else ``()``: the extra argument of a call."""
    return (p,) if takes_p(f) else ()


def p_star_table(fns: LoopFunctions, ref: Reference, p=()) -> np.ndarray:
    """P* (N m at the rotor) of every reference row, one row each, as the C harness makes it."""
    load = Buffered(fns.reference_load)
    extra = with_p(fns.reference_load, p)
    return np.array([load(ref.q[k], ref.qd[k], ref.qdd[k], *extra)[0].copy() for k in range(len(ref.t))])


def initial_plant_state(setup: Setup, ref: Reference, plant_p=None) -> np.ndarray:
    """The plant at rest on the reference's first point, with the current that holds it there
    (the plant's runtime coefficients ``plant_p``, default their defaults)."""
    q0 = ref.q[0]
    current = holding_current(setup.arm, setup.scenario, q0, plant_entries(setup), plant_p)
    return np.concatenate([q0, np.zeros(setup.arm.n), current])


def voltage_limit(c: Controller, faults: Faults) -> float:
    """The amplifier limit in force (V): the scenario's, else the arm file's; 0 means none."""
    if faults.voltage_limit > 0:
        return faults.voltage_limit
    return 0.0 if math.isinf(c.voltage_limit) else c.voltage_limit


def simulate(setup: Setup, ref: Reference, run: Run, fns: LoopFunctions | None = None,
             recorder=None, faults: Faults = NONE, p=None, plant_p=None, x0=None, plant_p_step=None) -> np.ndarray:
    """Closed loop over the whole reference; returns the log, one row per control period.
    ``recorder(k, inputs, outputs)``, if given, sees every controller_step call (controller_law
    with a P* table). ``p`` / ``plant_p``: the runtime parameters of the controller and of the plant
    (default: nominal, and the plant's defaults); ``x0``: the initial plant state (default: at rest,
    held, ``initial_plant_state``). ``plant_p_step = (time, plant_p)``: the plant's coefficients from
    the first period with t_k >= time (a drag step; Python only, the C harness has no such field)."""
    fns = fns or LoopFunctions.of(setup)
    p = np.array(controller_vector(setup) if p is None else p, dtype=float)
    plant_p = np.array(plant_vector(setup) if plant_p is None else plant_p, dtype=float)
    sensors, controller = Buffered(fns.measure), Buffered(fns.controller)
    table = p_star_table(fns, ref, p) if fns.law is not None else None
    law = Buffered(fns.law) if table is not None else None
    loaded, unloaded, gripper = Buffered(fns.plant), Buffered(fns.plant_unloaded), Buffered(fns.gripper)
    plant_extra = with_p(fns.plant, plant_p)
    step_extra = with_p(fns.controller, p)
    law_extra = () if law is None else with_p(fns.law, p)

    def plant(x, u, scale, dt, payload):
        return (loaded(x, u, scale, dt, payload, *plant_extra) if payload > 0
                else unloaded(x, u, scale, dt, *plant_extra))
    n, sc, f = setup.arm.n, setup.scenario, faults
    ts = setup.controller.control_period
    dt = ts / sc.plant_substeps
    rng = Rng(f.seed)
    u_limit = voltage_limit(setup.controller, f)
    x = initial_plant_state(setup, ref, plant_p) if x0 is None else np.array(x0, dtype=float)
    step_fn = fns.controller if table is None else fns.law
    state, mode = np.zeros(step_fn.nnz_in(step_fn.index_in("state"))), np.array(run.mode)
    u_prev = held = None
    log = np.empty((len(ref.t), log_layout(n).width))
    for k, t in enumerate(ref.t):
        q_true, x2_true, i_true = (v.copy() for v in sensors(x))
        q, x2, current = q_true.copy(), x2_true.copy(), i_true.copy()
        if f.encoder_counts > 0:
            q = np.array([quantize(v, f.encoder_counts) for v in q])
        if f.noise_x2 > 0:
            x2 = x2 + np.array([f.noise_x2 * rng.normal() for _ in range(n)])
        if f.noise_current > 0:
            current = current + np.array([f.noise_current * rng.normal() for _ in range(n)])
        if f.stuck_periods > 0 and held is not None and f.stuck_start <= t < f.stuck_start + f.stuck_periods * ts:
            q, x2, current = held
        held = (q, x2, current)
        if table is None:
            inputs = (q, x2, current, ref.q[k], ref.qd[k], ref.qdd[k], state, mode, u_limit, *step_extra)
            u, state, p_star, p_hat = (v.copy() for v in controller(*inputs))
        else:
            p_star = table[k]
            inputs = (q, x2, current, ref.q[k], ref.qd[k], ref.qdd[k], p_star, state, mode, u_limit, *law_extra)
            u, state, p_hat = (v.copy() for v in law(*inputs))
        if recorder is not None:
            recorder(k, inputs, (u, state, p_star, p_hat) if table is None else (u, state, p_hat))
        p = gripper(q_true)[0]
        d = p - ref.p[k]
        err = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) * 1e3   # the C harness's order
        log[k] = np.concatenate([[t], q_true, x2_true, i_true, u, p_star, p_hat, p, [err]])
        scale = sc.friction_step_scale if t >= sc.friction_step_time else 1.0
        if f.friction_step2_time > 0 and t >= f.friction_step2_time:
            scale = scale * f.friction_step2_scale
        payload = f.payload_mass if f.payload_mass > 0 and t >= f.payload_time else 0.0
        if plant_p_step is not None and t >= plant_p_step[0]:
            plant_extra = with_p(fns.plant, np.array(plant_p_step[1], dtype=float))
        step_dt, u_step = dt, u
        if f.jitter > 0:
            late = f.jitter * rng.uniform() * ts
            before = u if u_prev is None else u_prev
            if sc.jitter_step == "mean":       # one step with the period's mean voltage (loop.c's order)
                u_step = (late * before + (ts - late) * u) / ts
            else:
                x = plant(x, before, scale, late, payload)[0].copy()
                step_dt = (ts - late) / sc.plant_substeps
        for _ in range(sc.plant_substeps):
            x = plant(x, u_step, scale, step_dt, payload)[0].copy()
        u_prev = u
    return log


OBSERVER_BOUND_SHARE = 0.98   # |P_hat| >= this x J g*: the observer's estimate at its switching bound
WARNING_CAUSES = {"observer_bound": "an observer at its switching bound (|P_hat| >= 0.98 J g*): the disturbance it "
                                    "sees exceeds g*, its estimate is a bounded correction (docs/model.md, "
                                    "'Derived controller settings')",
                  "voltage_clamped": "the voltage clamped at the limit (|u| >= voltage_limit)",
                  "outside_limits": "a joint outside its position or speed limits"}


def warning_counts(setup: Setup, log: np.ndarray, run: Run, u_limit: float) -> dict:
    """Periods of a logged run (C harness or Python alike) per warning cause: {cause: {periods, share}}.
    The observer counts only where the run uses it; the speed is x2 / i_p."""
    n = setup.arm.n
    j = np.array([link.drive.J for link in setup.arm.links])
    i_p = np.array([link.drive.i_p for link in setup.arm.links])
    q, x2, u, p_hat = (log[:, 1 + k * n:1 + (k + 1) * n] for k in (0, 1, 3, 5))
    hits = {"observer_bound": (np.abs(p_hat) >= OBSERVER_BOUND_SHARE * j * setup.controller.g_star).any(axis=1)
            if run.mode[1] > 0 else np.zeros(len(log), bool),
            "voltage_clamped": (np.abs(u) >= u_limit).any(axis=1) if u_limit > 0 else np.zeros(len(log), bool),
            "outside_limits": np.zeros(len(log), bool)}
    for i, lim in enumerate(setup.limits):
        qd = x2[:, i] / i_p[i]
        hits["outside_limits"] |= (q[:, i] < lim.lower) | (q[:, i] > lim.upper) | (np.abs(qd) > lim.velocity)
    return {cause: {"periods": int(h.sum()), "share": float(h.mean())} for cause, h in hits.items()}
