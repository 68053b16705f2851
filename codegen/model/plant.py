"""The plant the closed loop is checked against: the "true" arm coupled with its drives.

``(J i_p^2 + M(q)) qdd = i_p (k_m I - k_v x2 - M_c) - h(q, qd)`` per joint with M coupling the
joints (eq. 1 with P = M qdd + h and x2 = i_p qd), ``L I' = k_g u - k_w x2 - R I``. The plant's
arm has the model's drag coefficients, added masses and added inertias times
``scenario.plant_fluid_scale``; its Coulomb friction is regularised, ``M_fr tanh(x2 / friction_speed)``,
because a hard sign chatters under a fixed-step Runge-Kutta step (rk3 by default; the controller
keeps the paper's sign).
With plant runtime entries (``description.parameters.plant_entries``) the true coefficients are the
plant functions' last input ``p`` instead (their defaults carry ``plant_fluid_scale``): one build
serves every draw of a campaign.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..description.model import Arm, scaled_fluid
from ..description.settings import Scenario
from .drives import current_rate, drive_param, rotor_torque
from .dynamics import gripper_jacobian, mass_and_bias
from .parameters import apply, function, symbols
from .rnea import rnea


def true_arm(arm: Arm, sc: Scenario, entries=()):
    """(the plant's arm, its p symbol): the runtime symbols of ``entries`` in place, or, baked,
    the model's fluid coefficients times ``sc.plant_fluid_scale``."""
    p = symbols(entries)
    return (apply(arm, entries, p) if entries else scaled_fluid(arm, sc.plant_fluid_scale)), p


def payload_terms(arm: Arm, q, qd, mass):
    """A point mass (kg) held at the gripper point: its joint-space mass matrix m J^T J and
    bias m J^T (J' qd - g) (J the gripper Jacobian, base frame)."""
    _, jac = gripper_jacobian(arm, q)
    jdot_qd = ca.jtimes(ca.mtimes(jac, qd), q, qd)
    return mass * ca.mtimes(jac.T, jac), mass * ca.mtimes(jac.T, jdot_qd - ca.DM(arm.gravity))


def plant_ode(arm: Arm, sc: Scenario, x, u, friction_scale, payload=0.0, mass=None):
    """State x = (q, qd, I) -> its time derivative, voltage u held; ``arm`` is the true arm
    (``true_arm``). ``payload=None``: no payload terms at all (not even zero ones). ``mass``: a
    joint-space arm mass matrix to use instead of M(q) (an integrator that freezes it over a step)."""
    n = arm.n
    q, qd, current = x[:n], x[n:2 * n], x[2 * n:]
    i_p = drive_param(arm, "i_p")
    x2 = i_p * qd
    m, h = mass_and_bias(arm, q, qd)
    if mass is not None:
        m = mass
    if payload is not None:
        m_payload, h_payload = payload_terms(arm, q, qd, payload)
        m, h = m + m_payload, h + h_payload
    m_total = m + ca.diag(drive_param(arm, "J") * i_p ** 2)
    coulomb = friction_scale * drive_param(arm, "M_fr") * ca.tanh(x2 / sc.friction_speed)
    drive = i_p * rotor_torque(arm, x2, current, coulomb, friction_scale)
    qdd = ca.solve(m_total, drive - h)
    return ca.vertcat(qd, qdd, current_rate(arm, x2, current, u))


# explicit Runge-Kutta tableaus (a rows, b): the plant's integrators
TABLEAUS = {
    "rk4": (((), (0.5,), (0.0, 0.5), (0.0, 0.0, 1.0)), (1 / 6, 1 / 3, 1 / 3, 1 / 6)),
    "rk3": (((), (0.5,), (-1.0, 2.0)), (1 / 6, 2 / 3, 1 / 6)),
    "heun": (((), (1.0,)), (0.5, 0.5)),
    "ralston": (((), (2 / 3,)), (0.25, 0.75)),
}


def _runge_kutta(ode, x, dt, tableau):
    rows, weights = tableau
    stages = []
    for row in rows:
        xs = x
        for a, k in zip(row, stages):
            if a != 0.0:
                xs = xs + (a * dt) * k
        stages.append(ode(xs))
    return x + dt * sum((w * k for w, k in zip(weights, stages)), 0)


def plant_step(arm: Arm, sc: Scenario, with_payload: bool = True, integrator: str | None = None,
               entries=()) -> ca.Function:
    """One step of the plant with the voltage held, by ``integrator`` (default the scenario's
    ``plant_integrator``): (x, u, friction_scale, dt[, payload][, p]) -> x+, ``p`` the plant's runtime
    ``entries``. ``with_payload=False``:
    ``NAME_plant_step_unloaded``, without the payload input and its terms (the gripper Jacobian).
    A ``*_frozen`` integrator evaluates the arm's mass matrix once per step, at its start.
    The ODE is a function of its own, called once per stage (``never_inline``: a CasADi call node,
    emitted as one static C function that each stage calls, not one copy of the dynamics per stage)."""
    n = arm.n
    method = integrator or sc.plant_integrator
    frozen = method.endswith("_frozen")
    tableau = TABLEAUS[method.removesuffix("_frozen")]
    x, u = ca.SX.sym("x", 3 * n), ca.SX.sym("u", n)
    scale, dt, payload = ca.SX.sym("friction_scale"), ca.SX.sym("dt"), ca.SX.sym("payload")
    xs = ca.SX.sym("xs", 3 * n)
    load = payload if with_payload else None
    plant, p = true_arm(arm, sc, entries)
    mass = None
    if frozen:
        mass, _ = mass_and_bias(plant, x[:n], x[n:2 * n])
    suffix = "" if with_payload else "_unloaded"
    rhs = plant_ode(plant, sc, xs, u, scale, load, mass)
    # the ODE's own inputs: what it depends on (no empty port: the emitters pass arrays)
    ports = [(v, name) for v, name in ((xs, "xs"), (x, "x"), (u, "u"), (scale, "friction_scale"),
                                       (payload, "payload"), (p, "p")) if v.numel() > 0 and ca.depends_on(rhs, v)]
    ode = ca.Function(f"{arm.name}_plant_ode{suffix}", [v for v, _ in ports], [rhs], [n for _, n in ports], ["xdot"],
                      {"cse": True, "never_inline": True})
    given = {"x": x, "u": u, "friction_scale": scale, "payload": payload, "p": p}
    x_next = _runge_kutta(lambda z: ode(*(z if name == "xs" else given[name] for _, name in ports)), x, dt, tableau)
    inputs, names = [x, u, scale, dt], ["x", "u", "friction_scale", "dt"]
    if with_payload:
        inputs, names = inputs + [payload], names + ["payload"]
    return function(f"{arm.name}_plant_step{suffix}", inputs, [x_next], names, ["x_next"], p)


def plant_step_batch(arm: Arm, sc: Scenario, lanes: int = 4, entries=()) -> tuple[ca.Function, ca.Function]:
    """``lanes`` independent plants per call, without payload: (x [lanes x 3n], u [lanes x n],
    friction_scale [lanes], dt [lanes][, p [lanes x size of p]]) -> x_next [lanes x 3n], row l =
    plant_step_unloaded of row l. Column-major storage puts element i of every lane side by side
    (i * lanes + l), the layout for SIMD across lanes. Returns (batched function, the one-lane
    function it repeats)."""
    one = plant_step(arm, sc, with_payload=False, entries=entries)
    n = arm.n
    x, u = ca.SX.sym("x", lanes, 3 * n), ca.SX.sym("u", lanes, n)
    scale, dt = ca.SX.sym("friction_scale", lanes), ca.SX.sym("dt", lanes)
    p = ca.SX.sym("p", lanes, len(entries))
    extra = [p] if entries else []
    rows = [one(x[l, :].T, u[l, :].T, scale[l], dt[l], *(r[l, :].T for r in extra)).T for l in range(lanes)]
    batch = ca.Function(f"{arm.name}_plant_step_batch", [x, u, scale, dt, *extra], [ca.vertcat(*rows)],
                        ["x", "u", "friction_scale", "dt", *(["p"] if entries else [])], ["x_next"], {"cse": True})
    return batch, one


def measure(arm: Arm) -> ca.Function:
    """The sensors: plant state (q, qd, I) -> measured q, motor speed x2 = i_p qd, current I."""
    n = arm.n
    x = ca.SX.sym("x", 3 * n)
    return ca.Function(f"{arm.name}_measure", [x], [x[:n], drive_param(arm, "i_p") * x[n:2 * n], x[2 * n:]],
                       ["x"], ["q", "x2", "I"])


def holding_current_function(arm: Arm, sc: Scenario, entries=()) -> ca.Function:
    """(q0, p) -> the current (A) that holds the plant at rest at q0 against gravity and buoyancy,
    ``p`` the plant's runtime ``entries``."""
    plant, p_sym = true_arm(arm, sc, entries)
    q = ca.SX.sym("q", arm.n)
    tau = rnea(plant, q, ca.SX.zeros(arm.n), ca.SX.zeros(arm.n))
    return ca.Function("holding_current", [q, p_sym], [tau / (drive_param(arm, "i_p") * drive_param(arm, "k_m"))])


def holding_current(arm: Arm, sc: Scenario, q0, entries=(), p=None) -> np.ndarray:
    """Current (A) that holds the plant at rest at q0 (the plant's runtime ``entries`` at the values
    ``p``, default their defaults)."""
    f = holding_current_function(arm, sc, entries)
    return np.array(f(q0, [e.nominal for e in entries] if p is None else p)).ravel()
