"""The passive vehicle under a prescribed arm motion: the joints follow a recording, only the vehicle
moves (thrusters held). State ``s = (p, quat, nu)`` (13): world position (m), attitude (unit quaternion
w, x, y, z), body velocity nu = (v, w).

With qdd known, the vehicle's equation ``M nu' - tau_free - T f - tau_arm(q, qd, qdd; nu, nu', g) = 0``
is affine in nu' alone: one 6x6 solve from its CasADi Jacobian (``response_ode``, the model itself).

``reaction_affine`` writes the arm's reaction at nu = 0 as what it exactly is there, an affine function
``w0(q, qd, qdd) + B(q, qd, qdd) nu' + C(q, qd, qdd) g_b`` of the vehicle's acceleration and of gravity
in the body frame (the RNEA is affine in the base acceleration and in gravity). ``frozen_response_ode``
uses it with the three evaluated in advance along a recording: the vehicle's equation then costs a
6x6 solve. What it leaves out is the reaction's dependence on the vehicle's own velocity (Coriolis
terms of the links with the vehicle's rates, drag from the vehicle carrying the arm through the water):
second order at a drifting vehicle's rates; tests/test_pool.py bounds the difference on a recorded trial.
``identification.rig`` screens the parameters with it and polishes the fit with the full model
(``parametric_response_ode``); the replay uses ``response_ode``.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..description.settings import Setup
from . import vehicle as vm
from .hang import arm_passes, gravity_in_frame0
from .plant import TABLEAUS, true_arm
from .rnea import Base

AFFINE_SIZE = 6 + 36 + 18     # w0, B (column-major 6x6), C (column-major 6x3) of one instant


def response_ode(setup: Setup) -> ca.Function:
    """(s, q, qd, qdd, f) -> (s', nu'): the full model (the arm's RNEA with its fluid terms on the moving base)."""
    arm = setup.arm
    s, f = ca.SX.sym("s", 13), ca.SX.sym("f", len(setup.vehicle.thrusters))
    q, qd, qdd = (ca.SX.sym(k, arm.n) for k in ("q", "qd", "qdd"))
    rate, dnu = _response(setup, setup.vehicle, s, q, qd, qdd, f)
    return ca.Function("vehicle_ode", [s, q, qd, qdd, f], [rate, dnu], {"cse": True})


def parametric_response_ode(setup: Setup, vehicle, theta) -> ca.Function:
    """(s, u = (q, qd, qdd) [3 n], theta) -> (s', nu'): the full model, thrusters off, with ``vehicle``'s
    fields holding the symbols ``theta`` (SX) where a fit puts them."""
    n = setup.arm.n
    s, u = ca.SX.sym("s", 13), ca.SX.sym("u", 3 * n)
    rate, dnu = _response(setup, vehicle, s, u[:n], u[n:2 * n], u[2 * n:], ca.DM.zeros(len(vehicle.thrusters)))
    return ca.Function("vehicle_ode", [s, u, theta], [rate, dnu], {"cse": True})


def _response(setup: Setup, veh, s, q, qd, qdd, f):
    plant, _ = true_arm(setup.arm, setup.scenario)
    quat, nu = s[3:7], s[7:]
    rot = vm.quat_rotation(quat)
    dnu = ca.SX.sym("nu_dot", 6)
    _, f0, n0 = arm_passes(plant, q, qd, qdd, Base(*vm.mount_motion(veh, nu, dnu)), gravity_in_frame0(veh, rot))
    residual = (ca.mtimes(vm.mass_matrix(veh), dnu) - vm.free_wrench(veh, nu, rot)
                - ca.mtimes(ca.DM(veh.configuration()), f) - vm.mount_wrench(veh, f0, n0))
    sol = ca.solve(ca.jacobian(residual, dnu), -ca.substitute(residual, dnu, ca.SX.zeros(6)))
    return _state_rate(quat, rot, nu, sol), sol


def _state_rate(quat, rot, nu, dnu):
    return ca.vertcat(ca.mtimes(rot, nu[:3]), vm.quat_rate(quat, nu[3:]), dnu)


def reaction_affine(setup: Setup) -> ca.Function:
    """(q, qd, qdd) -> (w0 [6], B [36], C [18]): the arm's reaction on the vehicle about the body origin
    (N, N m) at nu = 0 is ``w0 + B nu' + C g_b``, g_b gravity in the body frame (m/s^2)."""
    arm, veh = setup.arm, setup.vehicle
    plant, _ = true_arm(arm, setup.scenario)
    q, qd, qdd = (ca.SX.sym(k, arm.n) for k in ("q", "qd", "qdd"))
    dnu, g_b = ca.SX.sym("nu_dot", 6), ca.SX.sym("g_b", 3)
    r0 = ca.DM(np.array(veh.mount_rotation))
    _, f0, n0 = arm_passes(plant, q, qd, qdd, Base(*vm.mount_motion(veh, ca.DM.zeros(6), dnu)), ca.mtimes(r0.T, g_b))
    tau = vm.mount_wrench(veh, f0, n0)
    w0 = ca.substitute(tau, ca.vertcat(dnu, g_b), ca.DM.zeros(9))
    return ca.Function("reaction_affine", [q, qd, qdd],
                       [w0, ca.vec(ca.jacobian(tau, dnu)), ca.vec(ca.jacobian(tau, g_b))], {"cse": True})


def frozen_response_ode(veh, theta=None) -> ca.Function:
    """(s, a [AFFINE_SIZE], theta) -> (s', nu') with the arm's reaction ``a`` = (w0, B, C) of the instant
    (``reaction_affine``) and the thrusters off; ``veh``'s fields may hold the symbols ``theta`` (SX)."""
    theta = ca.SX(0, 1) if theta is None else theta
    s, a = ca.SX.sym("s", 13), ca.SX.sym("a", AFFINE_SIZE)
    quat, nu = s[3:7], s[7:]
    rot = vm.quat_rotation(quat)
    w0, b, c = a[:6], ca.reshape(a[6:42], 6, 6), ca.reshape(a[42:], 6, 3)
    g_b = ca.mtimes(rot.T, ca.DM([0.0, 0.0, -vm.G]))
    dnu = ca.solve(vm.mass_matrix(veh) - b, vm.free_wrench(veh, nu, rot) + w0 + ca.mtimes(c, g_b))
    return ca.Function("frozen_ode", [s, a, theta], [_state_rate(quat, rot, nu, dnu), dnu])


def rk4_step(rate: ca.Function, dt: float, width: int, extra: tuple[int, ...] = ()) -> ca.Function:
    """(s, u [3 width], *extra) -> (s+, nu' at the start): one RK4 step of ``rate(s, u_k, *extra)`` ->
    (s', nu') with the prescribed inputs at the start, the middle and the end of the step (u_0, u_1,
    u_2), ``extra`` inputs of those sizes held; the quaternion renormalised."""
    s, u = ca.SX.sym("s", 13), ca.SX.sym("u", 3 * width)
    args = [ca.SX.sym(f"e{k}", size) for k, size in enumerate(extra)]
    rows, weights = TABLEAUS["rk4"]
    at_stage = (0, 1, 1, 2)                       # RK4's stage times: start, middle, middle, end
    stages, first = [], None
    for row, k in zip(rows, at_stage):
        xs = s
        for coef, prev in zip(row, stages):
            if coef != 0.0:
                xs = xs + (coef * dt) * prev
        out = rate(xs, u[k * width:(k + 1) * width], *args)
        first = out[1] if first is None else first
        stages.append(out[0])
    nxt = s + dt * sum((w * k for w, k in zip(weights, stages)), 0)
    nxt = ca.vertcat(nxt[:3], nxt[3:7] / ca.norm_2(nxt[3:7]), nxt[7:])
    return ca.Function("rk4_step", [s, u, *args], [nxt, first])


def attitude_quaternion(roll, pitch, yaw=0.0):
    """(w, x, y, z) of R = Rz(yaw) Ry(pitch) Rx(roll) (numbers or CasADi)."""
    lib = ca if isinstance(roll, (ca.SX, ca.MX)) else np
    cr, sr, cp, sp = lib.cos(roll / 2), lib.sin(roll / 2), lib.cos(pitch / 2), lib.sin(pitch / 2)
    cy, sy = lib.cos(yaw / 2), lib.sin(yaw / 2)
    parts = (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
             cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)
    return ca.vertcat(*parts) if lib is ca else np.array(parts)
