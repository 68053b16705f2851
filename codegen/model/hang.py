"""Hang mode's functions: the arm with its drives on a hovering vehicle, as one plant (CasADi).

Plant state ``X = (q, qd, I, p, quat, nu)``: the arm's joints and currents, the vehicle's world
position (m), attitude (unit quaternion w, x, y, z) and body velocity nu = (v, w). The accelerations
are coupled: the arm's joint equation needs the vehicle's acceleration (rnea's base inputs), the
vehicle's needs the arm's reaction (base_wrench), which depends on qdd and on the vehicle's
acceleration. Both are affine in z = (qdd, nu'), so the residual r(z) of the joint equations
``tau_rnea + J i_p^2 qdd - i_p tau_rotor = 0`` and ``M nu' - tau_free - T f - tau_arm = 0`` is
``A z + r(0)`` with A = dr/dz (a CasADi Jacobian, exact); one linear solve per evaluation gives both.
Gravity reaches the arm in frame 0 from the vehicle's attitude. The step is the scenario's Runge-Kutta
integrator with the voltages and thrusts held; the quaternion is renormalised after each step.
These are what ``simulation.hang`` evaluates and what ``export.catalog.vehicle_exports`` generates
into C for an arm with a vehicle.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..description.settings import Setup
from ..description.vehicle import Vehicle
from .drives import current_rate, drive_param, rotor_torque
from .dynamics import gripper_position
from .plant import TABLEAUS, _runge_kutta, true_arm
from .rnea import Base, backward_pass, forward_pass
from . import vehicle as vm


def arm_passes(arm, q, qd, qdd, base: Base, g0):
    """(tau, f0, n0): joint torques and the wrench the vehicle applies at the mount (frame 0) with
    gravity ``g0`` (m/s^2, frame 0) as an input instead of the arm file's constant."""
    motions, rots, origins = forward_pass(arm, q, qd, qdd, base, g0)
    tau, force, moment = backward_pass(arm, motions, rots, origins)
    f0 = ca.mtimes(rots[0].T, force)
    return tau, f0, ca.mtimes(rots[0].T, moment) + ca.cross(origins[0], f0)


def gravity_in_frame0(veh: Vehicle, rot):
    """World gravity (0, 0, -G) in the arm's frame 0 for the body-to-world rotation ``rot``."""
    return ca.mtimes(ca.DM(np.array(veh.mount_rotation)).T, ca.mtimes(rot.T, ca.DM([0.0, 0.0, -vm.G])))


def hang_ode(setup: Setup) -> ca.Function:
    """(X, u V, f N thrusts, friction_scale) -> (X', nu', reaction wrench on the vehicle N, N m)."""
    arm, veh = setup.arm, setup.vehicle
    plant, _ = true_arm(arm, setup.scenario)
    n = arm.n
    x = ca.SX.sym("X", 3 * n + 13)
    u, f, scale = ca.SX.sym("u", n), ca.SX.sym("f", len(veh.thrusters)), ca.SX.sym("friction_scale")
    q, qd, current = x[:n], x[n:2 * n], x[2 * n:3 * n]
    quat, nu = x[3 * n + 3:3 * n + 7], x[3 * n + 7:]
    rot = vm.quat_rotation(quat)
    z = ca.SX.sym("z", n + 6)
    qdd, dnu = z[:n], z[n:]
    tau, f0, n0 = arm_passes(plant, q, qd, qdd, Base(*vm.mount_motion(veh, nu, dnu)), gravity_in_frame0(veh, rot))
    i_p = drive_param(plant, "i_p")
    x2 = i_p * qd
    coulomb = scale * drive_param(plant, "M_fr") * ca.tanh(x2 / setup.scenario.friction_speed)
    drive = i_p * rotor_torque(plant, x2, current, coulomb, scale)
    reaction = vm.mount_wrench(veh, f0, n0)
    thrust = ca.mtimes(ca.DM(veh.configuration()), f)
    residual = ca.vertcat(tau + drive_param(plant, "J") * i_p ** 2 * qdd - drive,
                          ca.mtimes(vm.mass_matrix(veh), dnu) - vm.free_wrench(veh, nu, rot) - thrust - reaction)
    zero = ca.SX.zeros(n + 6)
    sol = ca.solve(ca.jacobian(residual, z), -ca.substitute(residual, z, zero))
    react = ca.substitute(reaction, z, sol)
    xdot = ca.vertcat(qd, sol[:n], current_rate(plant, x2, current, u), ca.mtimes(rot, nu[:3]),
                      vm.quat_rate(quat, nu[3:]), sol[n:])
    return ca.Function(f"{arm.name}_hang_ode", [x, u, f, scale], [xdot, sol[n:], react],
                       ["X", "u", "f", "friction_scale"], ["X_dot", "nu_dot", "reaction"], {"cse": True})


def hang_step(setup: Setup) -> ca.Function:
    """(X, u, f, friction_scale, dt) -> X+ (quaternion renormalised), by the scenario's integrator."""
    ode = hang_ode(setup)
    n = setup.arm.n
    x, dt = ca.SX.sym("X", 3 * n + 13), ca.SX.sym("dt")
    u, f, scale = ca.SX.sym("u", n), ca.SX.sym("f", len(setup.vehicle.thrusters)), ca.SX.sym("friction_scale")
    method = setup.scenario.plant_integrator.removesuffix("_frozen")
    nxt = _runge_kutta(lambda s: ode(s, u, f, scale)[0], x, dt, TABLEAUS[method])
    quat = nxt[3 * n + 3:3 * n + 7]
    nxt = ca.vertcat(nxt[:3 * n + 3], quat / ca.norm_2(quat), nxt[3 * n + 7:])
    return ca.Function(f"{setup.arm.name}_hang_step", [x, u, f, scale, dt], [nxt],
                       ["X", "u", "f", "friction_scale", "dt"], ["X_next"], {"cse": True})


def hang_load(setup: Setup) -> ca.Function:
    """(q_d, qd_d, qdd_d, nu, nu_dot, quat) -> P* (N m at the rotor): the reference load with the
    vehicle's measured motion and attitude as rnea's base inputs (the model's arm)."""
    arm, veh = setup.arm, setup.vehicle
    n = arm.n
    q, qd, qdd = (ca.SX.sym(s, n) for s in ("q_d", "qd_d", "qdd_d"))
    nu, dnu, quat = ca.SX.sym("nu", 6), ca.SX.sym("nu_dot", 6), ca.SX.sym("quat", 4)
    g0 = gravity_in_frame0(veh, vm.quat_rotation(quat))
    tau, _, _ = arm_passes(arm, q, qd, qdd, Base(*vm.mount_motion(veh, nu, dnu)), g0)
    return ca.Function(f"{arm.name}_hang_load", [q, qd, qdd, nu, dnu, quat], [tau / drive_param(arm, "i_p")],
                       ["q_d", "qd_d", "qdd_d", "nu", "nu_dot", "quat"], ["P_star"], {"cse": True})


def vehicle_motion(setup: Setup) -> ca.Function:
    """(nu, nu_prev) -> nu' by difference over one control period (m/s^2, rad/s^2, body frame): the
    measured vehicle acceleration hang_load takes."""
    nu, prev = ca.SX.sym("nu", 6), ca.SX.sym("nu_prev", 6)
    return ca.Function(f"{setup.arm.name}_vehicle_motion", [nu, prev], [(nu - prev) / setup.controller.control_period],
                       ["nu", "nu_prev"], ["nu_dot"])


def static_reaction(setup: Setup) -> ca.Function:
    """q -> the arm's reaction (N, N m, body frame) on a level vehicle at rest, the arm still at q:
    its weight and buoyancy, what the station keeper feeds forward from the joint encoders (the
    model's arm: firmware knows no more; at rest the plant's fluid scale changes nothing)."""
    arm, veh = setup.arm, setup.vehicle
    q = ca.SX.sym("q", arm.n)
    zero = ca.SX.zeros(arm.n)
    still = Base(*(ca.SX.zeros(3) for _ in range(4)))
    _, f0, n0 = arm_passes(arm, q, zero, zero, still, gravity_in_frame0(veh, ca.DM.eye(3)))
    return ca.Function(f"{arm.name}_static_reaction", [q], [vm.mount_wrench(veh, f0, n0)], ["q"], ["reaction"],
                       {"cse": True})


def hang_log(setup: Setup) -> ca.Function:
    """(X, u, f, friction_scale, p_d) -> what a log row shows besides the state: the gripper in the
    world (m), its distance to the path point p_d (mm; p_d in frame 0 of the vehicle where it started,
    level at the origin), roll, pitch, yaw (rad, ZYX) and the true body-frame acceleration of the
    vehicle v' + w x v (m/s^2) at this state and input."""
    arm, veh, n = setup.arm, setup.vehicle, setup.arm.n
    x, u = ca.SX.sym("X", 3 * n + 13), ca.SX.sym("u", n)
    f, scale, p_d = ca.SX.sym("f", len(veh.thrusters)), ca.SX.sym("friction_scale"), ca.SX.sym("p_d", 3)
    pos, quat, nu = x[3 * n:3 * n + 3], x[3 * n + 3:3 * n + 7], x[3 * n + 7:]
    mount_p, mount_r = ca.DM(veh.mount_position), ca.DM(np.array(veh.mount_rotation))
    grip = pos + ca.mtimes(vm.quat_rotation(quat), mount_p + ca.mtimes(mount_r, gripper_position(arm)(x[:n])))
    err = ca.norm_2(grip - (mount_p + ca.mtimes(mount_r, p_d))) * 1e3
    w, xx, y, z = (quat[i] for i in range(4))
    rpy = ca.vertcat(ca.atan2(2 * (w * xx + y * z), 1 - 2 * (xx * xx + y * y)),
                     ca.asin(ca.fmin(ca.fmax(2 * (w * y - z * xx), -1.0), 1.0)),
                     ca.atan2(2 * (w * z + xx * y), 1 - 2 * (y * y + z * z)))
    acc = hang_ode(setup)(x, u, f, scale)[1][:3] + ca.cross(nu[3:], nu[:3])
    return ca.Function(f"{arm.name}_hang_log", [x, u, f, scale, p_d], [grip, err, rpy, acc],
                       ["X", "u", "f", "friction_scale", "p_d"], ["p_world", "err_mm", "rpy", "acc"], {"cse": True})
