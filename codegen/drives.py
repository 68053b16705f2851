"""Drive laws of the paper (sections 4-5, SPEC sections 3-5), vectorised over the n joints.

Drive (eq. 1), per joint, motor side: ``q' = x2 / i_p``,
``J x2' = k_m I - k_v x2 - M_c(x2) - P / i_p + (unmodelled)``, ``L I' = k_g u - k_w x2 - R I``.

Observer (eq. 3 with the convergent signs of SPEC 4): with ``e = x2 - x2_hat``,
``x2_hat' = -(k_v/J) x2 + (k_m/J) I - M_c/J - P*/J + k e + g* sign(e)``, so
``e' = d - k e - g* sign(e)`` slides once ``g* > |d|`` and the low-passed switching term
``d_hat = LPF(g* sign(e))`` estimates d. The residual torque at the rotor is ``P_hat = -J d_hat``.
Discretised over one control period Ts: forward Euler for x2_hat, the exact step response of the
first-order filter (``d_f += (1 - exp(-Ts/tau)) (g* sign(e) - d_f)``, stable for any Ts).

SACD (eq. 6): ``u = u_hat + R/(k_g k_m) (k_v x2 + P* + P_hat + M_c)``. The *extended* law also
cancels back-EMF and the rotor inertia of the reference motion (SPEC 7):
``+ (k_w/k_g) x2 + R J i_p qdd_d / (k_g k_m)``, so that the PID only sees the tracking error.

PID on the position error of the output angle (``pid_angle = "output"``, e = q_d - q) or of the
motor angle (``"motor"``, e = i_p (q_d - q)); derivative from the measured speed,
``e' = qd_d - x2 / i_p`` (times i_p for the motor angle), no numerical differencing.
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

from .arm import Arm, scaled_fluid
from .dynamics import mass_and_bias
from .rnea import forward_kinematics, rnea



def drive_param(arm: Arm, key: str) -> ca.DM:
    """One drive parameter for every joint, as an n-vector."""
    return ca.DM([getattr(link.drive, key) for link in arm.links])


def coulomb(arm: Arm, x2, scale=1.0):
    """The controller's nominal Coulomb friction M_fr sign(x2), 0 at x2 = 0 (paper), N m."""
    return scale * drive_param(arm, "M_fr") * ca.sign(x2)


def observer_step(arm: Arm, x2, current, p_star, x2_hat, d_f, signs: str = "convergent"):
    """One control period of the diagnostic observer; returns (x2_hat+, d_f+, P_hat).

    ``signs="printed"`` is eq. (3) as printed (``- k e + v``, ``v = -g* sign(e)``), which diverges;
    it exists so that a test can pin the convention."""
    c = arm.controller
    j, k_m, k_v = drive_param(arm, "J"), drive_param(arm, "k_m"), drive_param(arm, "k_v")
    e = x2 - x2_hat
    sign = 1.0 if signs == "convergent" else -1.0
    switching = sign * c.g_star * ca.sign(e)
    x2_hat_dot = (-k_v * x2 + k_m * current - coulomb(arm, x2) - p_star) * (1.0 / j) + sign * c.k_obs * e + switching
    x2_hat_next = x2_hat + c.control_period * x2_hat_dot
    d_f_next = d_f + (1.0 - math.exp(-c.control_period / c.tau_filter)) * (switching - d_f)
    return x2_hat_next, d_f_next, -j * d_f_next


def sacd_voltage(arm: Arm, u_hat, x2, p_star, p_hat, qdd_d, extended):
    """Self-adjusting correction device, eq. (6), plus the extended terms when extended = 1. V."""
    r, k_g, k_m = drive_param(arm, "R"), drive_param(arm, "k_g"), drive_param(arm, "k_m")
    k_v, k_w = drive_param(arm, "k_v"), drive_param(arm, "k_w")
    j, i_p = drive_param(arm, "J"), drive_param(arm, "i_p")
    # constant factors are folded here, so the generated code multiplies and never divides
    printed = (r / (k_g * k_m)) * (k_v * x2 + p_star + p_hat + coulomb(arm, x2))
    cancel = (k_w / k_g) * x2 + (r * j * i_p / (k_g * k_m)) * qdd_d
    return u_hat + printed + extended * cancel


def pid(arm: Arm, q, x2, q_d, qd_d, integral):
    """PID voltage u_hat (V) and the integral state (rad s) after this period."""
    c = arm.controller
    i_p = drive_param(arm, "i_p")
    gain = i_p if c.pid_angle == "motor" else 1.0
    e = gain * (q_d - q)
    e_dot = gain * (qd_d - x2 * (1.0 / i_p))
    integral_next = integral + c.control_period * e
    return c.k_p * e + c.k_i * integral_next + c.k_d * e_dot, integral_next


def saturate(u, u_limit):
    """|u| <= u_limit (V) where u_limit > 0; no limit where u_limit <= 0."""
    return ca.if_else(u_limit > 0, ca.fmin(ca.fmax(u, -u_limit), u_limit), u)


def anti_windup(integral, integral_next, error, u, u_limit):
    """Conditional integration: freeze the integral while the voltage saturates in the direction
    the error pushes it."""
    winding = ca.logic_and(ca.logic_and(u_limit > 0, ca.fabs(u) > u_limit), error * u > 0)
    return ca.if_else(winding, integral, integral_next)


def controller_step(arm: Arm) -> ca.Function:
    """One control period: measurements + references + state + mode -> voltages, next state."""
    n = arm.n
    q, x2, current = ca.SX.sym("q", n), ca.SX.sym("x2", n), ca.SX.sym("I", n)
    q_d, qd_d, qdd_d = ca.SX.sym("q_d", n), ca.SX.sym("qd_d", n), ca.SX.sym("qdd_d", n)
    state, mode, u_limit = ca.SX.sym("state", 3 * n), ca.SX.sym("mode", 3), ca.SX.sym("u_limit")
    x2_hat, d_f, integral = state[:n], state[n:2 * n], state[2 * n:]
    i_p = drive_param(arm, "i_p")
    if arm.controller.load_from == "reference":
        load = rnea(arm, q_d, qd_d, qdd_d)
    else:
        load = rnea(arm, q, x2 * (1.0 / i_p), qdd_d)
    p_star = load * (1.0 / i_p)
    x2_hat_n, d_f_n, p_hat = observer_step(arm, x2, current, p_star, x2_hat, d_f)
    u_hat, integral_n = pid(arm, q, x2, q_d, qd_d, integral)
    u_sacd = sacd_voltage(arm, u_hat, x2, p_star, mode[1] * p_hat, qdd_d, mode[2])
    u_free = ca.if_else(mode[0] > 0.5, u_sacd, u_hat)
    integral_n = anti_windup(integral, integral_n, q_d - q, u_free, u_limit)
    u = saturate(u_free, u_limit)
    return ca.Function(f"{arm.name}_controller_step",
                       [q, x2, current, q_d, qd_d, qdd_d, state, mode, u_limit],
                       [u, ca.vertcat(x2_hat_n, d_f_n, integral_n), p_star, p_hat],
                       ["q", "x2", "I", "q_d", "qd_d", "qdd_d", "state", "mode", "u_limit"],
                       ["u", "state_next", "P_star", "P_hat"], {"cse": True})


def payload_terms(arm: Arm, q, qd, mass):
    """A point mass (kg) held at the gripper point: its joint-space mass matrix m J^T J and
    bias m J^T (J' qd - g) (J the gripper Jacobian, base frame)."""
    p = forward_kinematics(arm, q)
    jac = ca.jacobian(p, q)
    jdot_qd = ca.jtimes(ca.mtimes(jac, qd), q, qd)
    return mass * ca.mtimes(jac.T, jac), mass * ca.mtimes(jac.T, jdot_qd - ca.DM(arm.gravity))


def plant_ode(arm: Arm, x, u, friction_scale, payload=0.0):
    """Coupled arm + drives (SPEC 3), state x = (q, qd, I); the plant's own ("true") arm.

    ``(J i_p^2 + M(q)) qdd = i_p k_m I - k_v i_p^2 qd - i_p M_c(i_p qd) - h(q, qd)``,
    ``L I' = k_g u - k_w i_p qd - R I``. Coulomb friction is regularised,
    ``M_fr tanh(x2 / friction_speed)``: a hard sign chatters under fixed-step RK4."""
    n, sc = arm.n, arm.scenario
    true_arm = scaled_fluid(arm, sc.plant_fluid_scale)
    q, qd, current = x[:n], x[n:2 * n], x[2 * n:]
    p = {k: drive_param(arm, k) for k in ("J", "R", "L", "k_g", "i_p", "k_w", "k_m", "k_v", "M_fr")}
    x2 = p["i_p"] * qd
    m, h = mass_and_bias(true_arm, q, qd)
    m_payload, h_payload = payload_terms(true_arm, q, qd, payload)
    m, h = m + m_payload, h + h_payload
    m_total = m + ca.diag(p["J"] * p["i_p"] ** 2)
    friction = friction_scale * (p["k_v"] * x2 + p["M_fr"] * ca.tanh(x2 / sc.friction_speed))
    qdd = ca.solve(m_total, p["i_p"] * (p["k_m"] * current - friction) - h)
    current_dot = (p["k_g"] * u - p["k_w"] * x2 - p["R"] * current) * (1.0 / p["L"])
    return ca.vertcat(qd, qdd, current_dot)


def plant_step(arm: Arm) -> ca.Function:
    """One classical RK4 step of the plant, voltage held: (x, u, friction_scale, dt, payload) -> x+."""
    n = arm.n
    x, u = ca.SX.sym("x", 3 * n), ca.SX.sym("u", n)
    scale, dt, payload = ca.SX.sym("friction_scale"), ca.SX.sym("dt"), ca.SX.sym("payload")
    xs, us, ss, ps = ca.SX.sym("xs", 3 * n), ca.SX.sym("us", n), ca.SX.sym("ss"), ca.SX.sym("ps")
    ode = ca.Function("ode", [xs, us, ss, ps], [plant_ode(arm, xs, us, ss, ps)])
    k1 = ode(x, u, scale, payload)
    k2 = ode(x + dt / 2 * k1, u, scale, payload)
    k3 = ode(x + dt / 2 * k2, u, scale, payload)
    k4 = ode(x + dt * k3, u, scale, payload)
    x_next = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function(f"{arm.name}_plant_step", [x, u, scale, dt, payload], [x_next],
                       ["x", "u", "friction_scale", "dt", "payload"], ["x_next"], {"cse": True})


def measure(arm: Arm) -> ca.Function:
    """The sensors: plant state (q, qd, I) -> measured q, motor speed x2 = i_p qd, current I."""
    n = arm.n
    x = ca.SX.sym("x", 3 * n)
    return ca.Function(f"{arm.name}_measure", [x], [x[:n], drive_param(arm, "i_p") * x[n:2 * n], x[2 * n:]],
                       ["x"], ["q", "x2", "I"])


def holding_current(arm: Arm, q0) -> np.ndarray:
    """Current (A) that holds the plant at rest at q0 against gravity and buoyancy."""
    true_arm = scaled_fluid(arm, arm.scenario.plant_fluid_scale)
    q = ca.SX.sym("q", arm.n)
    h = ca.Function("h", [q], [rnea(true_arm, q, ca.SX.zeros(arm.n), ca.SX.zeros(arm.n))])
    tau = np.array(h(q0)).ravel()
    i_p, k_m = np.array(drive_param(arm, "i_p")).ravel(), np.array(drive_param(arm, "k_m")).ravel()
    return tau / (i_p * k_m)


def _vector_function(arm: Arm, name: str, law, inputs: list[str], outputs: list[str], scalars=()):
    syms = [ca.SX.sym(s, 1 if s in scalars else arm.n) for s in inputs]
    outs = law(arm, *syms)
    outs = outs if isinstance(outs, tuple) else (outs,)
    return ca.Function(f"{arm.name}_{name}", syms, list(outs), inputs, outputs, {"cse": True})


def observer_function(arm: Arm, signs: str = "convergent") -> ca.Function:
    def law(a, *args):
        return observer_step(a, *args, signs=signs)
    return _vector_function(arm, "observer_step", law, ["x2", "I", "P_star", "x2_hat", "d_f"],
                            ["x2_hat_next", "d_f_next", "P_hat"])


def sacd_function(arm: Arm) -> ca.Function:
    return _vector_function(arm, "sacd_voltage", sacd_voltage, ["u_hat", "x2", "P_star", "P_hat", "qdd_d",
                                                                "extended"], ["u"], scalars=("extended",))


def pid_function(arm: Arm) -> ca.Function:
    return _vector_function(arm, "pid", pid, ["q", "x2", "q_d", "qd_d", "integral"], ["u_hat", "integral_next"])
