"""The plant the closed loop is checked against: the "true" arm coupled with its drives.

``(J i_p^2 + M(q)) qdd = i_p (k_m I - k_v x2 - M_c) - h(q, qd)`` per joint with M coupling the
joints (eq. 1 with P = M qdd + h and x2 = i_p qd), ``L I' = k_g u - k_w x2 - R I``. The plant's
arm has the model's drag coefficients, added masses and added inertias times
``scenario.plant_fluid_scale``; its Coulomb friction is regularised, ``M_fr tanh(x2 / friction_speed)``,
because a hard sign chatters under fixed-step RK4 (the controller keeps the paper's sign).
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..description.model import Arm, scaled_fluid
from ..description.settings import Scenario
from .drives import current_rate, drive_param, rotor_torque
from .dynamics import gripper_jacobian, mass_and_bias
from .rnea import rnea


def payload_terms(arm: Arm, q, qd, mass):
    """A point mass (kg) held at the gripper point: its joint-space mass matrix m J^T J and
    bias m J^T (J' qd - g) (J the gripper Jacobian, base frame)."""
    _, jac = gripper_jacobian(arm, q)
    jdot_qd = ca.jtimes(ca.mtimes(jac, qd), q, qd)
    return mass * ca.mtimes(jac.T, jac), mass * ca.mtimes(jac.T, jdot_qd - ca.DM(arm.gravity))


def plant_ode(arm: Arm, sc: Scenario, x, u, friction_scale, payload=0.0):
    """State x = (q, qd, I) -> its time derivative, voltage u held."""
    n = arm.n
    true_arm = scaled_fluid(arm, sc.plant_fluid_scale)
    q, qd, current = x[:n], x[n:2 * n], x[2 * n:]
    i_p = drive_param(arm, "i_p")
    x2 = i_p * qd
    m, h = mass_and_bias(true_arm, q, qd)
    m_payload, h_payload = payload_terms(true_arm, q, qd, payload)
    m_total = m + m_payload + ca.diag(drive_param(arm, "J") * i_p ** 2)
    coulomb = friction_scale * drive_param(arm, "M_fr") * ca.tanh(x2 / sc.friction_speed)
    drive = i_p * rotor_torque(arm, x2, current, coulomb, friction_scale)
    qdd = ca.solve(m_total, drive - (h + h_payload))
    return ca.vertcat(qd, qdd, current_rate(arm, x2, current, u))


def plant_step(arm: Arm, sc: Scenario) -> ca.Function:
    """One classical RK4 step of the plant, voltage held: (x, u, friction_scale, dt, payload) -> x+."""
    n = arm.n
    x, u = ca.SX.sym("x", 3 * n), ca.SX.sym("u", n)
    scale, dt, payload = ca.SX.sym("friction_scale"), ca.SX.sym("dt"), ca.SX.sym("payload")
    xs, us, ss, ps = ca.SX.sym("xs", 3 * n), ca.SX.sym("us", n), ca.SX.sym("ss"), ca.SX.sym("ps")
    ode = ca.Function("ode", [xs, us, ss, ps], [plant_ode(arm, sc, xs, us, ss, ps)])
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


def holding_current(arm: Arm, sc: Scenario, q0) -> np.ndarray:
    """Current (A) that holds the plant at rest at q0 against gravity and buoyancy."""
    true_arm = scaled_fluid(arm, sc.plant_fluid_scale)
    q = ca.SX.sym("q", arm.n)
    h = ca.Function("h", [q], [rnea(true_arm, q, ca.SX.zeros(arm.n), ca.SX.zeros(arm.n))])
    tau = np.array(h(q0)).ravel()
    i_p, k_m = np.array(drive_param(arm, "i_p")).ravel(), np.array(drive_param(arm, "k_m")).ravel()
    return tau / (i_p * k_m)
