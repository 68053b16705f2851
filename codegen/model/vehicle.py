"""The hovering vehicle: Fossen's 6-DOF equations in the body frame, and the thrusts' shares of their
limits (the allocation and the station keeper, as CasADi functions: model.station).

``(M_RB + M_A) nu' + C_RB(nu) nu + C_A(nu) nu + D(nu) nu = tau_g + tau_thrust + tau_arm`` with
nu = (v, w) the body-frame linear and angular velocity of the body origin, both Coriolis matrices in
the momentum form ``C(nu) nu = (w x p, w x h + v x p)``, (p, h) = M nu (Kirchhoff; nu^T C nu = 0 for
any symmetric M), ``D(nu) = diag(D_l) + diag(D_q) |nu|`` (diagonal damping), ``tau_g`` weight at the
CG and buoyancy at the CB with the attitude, ``tau_arm`` the arm's reaction carried from the mount
to the body origin. Attitude: the unit quaternion (w, x, y, z) of the body in the world frame
(z up, gravity -9.81 m/s^2 along it); ``q' = 1/2 q (0, w)``. Units SI.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..description.vehicle import GRAVITY, Vehicle

G = GRAVITY  # m/s^2, world gravity magnitude (world z up)


def _ca(value):
    """A field as a CasADi matrix: DM of a number or tuple, or the symbol a fit put there (SX/MX)."""
    return value if isinstance(value, (ca.SX, ca.MX)) else ca.DM(np.array(value, dtype=float))


def quat_rotation(quat):
    """Body-to-world rotation matrix of the unit quaternion (w, x, y, z) (SX or numpy)."""
    w, x, y, z = (quat[i] for i in range(4))
    rows = [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]
    if isinstance(quat, np.ndarray):
        return np.array(rows, dtype=float)
    return ca.vertcat(*(ca.horzcat(*r) for r in rows))


def quat_rate(quat, w):
    """q' = 1/2 q (x) (0, w), w in the body frame, rad/s."""
    qw, qv = quat[0], quat[1:4]
    return 0.5 * ca.vertcat(-ca.dot(qv, w), qw * w + ca.cross(qv, w))


def coriolis(m, nu):
    """C(nu) nu for a symmetric 6x6 M: (w x p, w x h + v x p), (p, h) = M nu."""
    ph = ca.mtimes(_ca(m), nu)
    v, w, p, h = nu[:3], nu[3:], ph[:3], ph[3:]
    return ca.vertcat(ca.cross(w, p), ca.cross(w, h) + ca.cross(v, p))


def damping(veh: Vehicle, nu):
    """D(nu) nu, diagonal linear and quadratic: N, N m."""
    lin, quad = _ca(veh.linear_damping), _ca(veh.quadratic_damping)
    return lin * nu + quad * ca.fabs(nu) * nu


def restoring(veh: Vehicle, rot):
    """Weight at the CG and buoyancy at the CB as a body wrench (N, N m) for body-to-world ``rot``:
    the vehicle's and every fixed body's ([[vehicle.body]]), each at its own centres."""
    up = ca.mtimes(rot.T, ca.DM([0.0, 0.0, 1.0]))        # world up in the body frame
    parts = [(veh.mass, veh.cg, veh.buoyancy, veh.cb)] + [(b.mass, b.com, b.buoyancy, b.cob) for b in veh.bodies]
    force, moment = ca.DM.zeros(3), ca.DM.zeros(3)
    for mass, cg, buoyancy, cb in parts:
        f_w, f_b = -mass * G * up, buoyancy * up
        force = force + f_w + f_b
        moment = moment + ca.cross(_ca(cg), f_w) + ca.cross(_ca(cb), f_b)
    return ca.vertcat(force, moment)


def mass_matrix(veh: Vehicle):
    """M = M_RB + M_A (6x6, about the body origin): numpy, or SX/MX where a fit made the added mass a symbol."""
    if isinstance(veh.added_mass, (ca.SX, ca.MX)):
        return ca.DM(veh.rigid_mass_matrix()) + veh.added_mass
    return veh.rigid_mass_matrix() + np.array(veh.added_mass)


def free_wrench(veh: Vehicle, nu, rot):
    """Everything but inertia, thrust and arm: -C_RB nu - C_A nu - D nu + tau_g (N, N m)."""
    return (-coriolis(veh.rigid_mass_matrix(), nu) - coriolis(veh.added_mass, nu)
            - damping(veh, nu) + restoring(veh, rot))


def mount_wrench(veh: Vehicle, f0, n0):
    """The arm's reaction on the vehicle about the body origin, body frame, from the wrench (f0, n0)
    the vehicle applies to the arm at the mount (frame 0): -(R0 f0, R0 n0 + r0 x R0 f0)."""
    r0, p0 = ca.DM(np.array(veh.mount_rotation)), ca.DM(veh.mount_position)
    f = ca.mtimes(r0, f0)
    return -ca.vertcat(f, ca.mtimes(r0, n0) + ca.cross(p0, f))


def mount_motion(veh: Vehicle, nu, dnu):
    """The vehicle's motion at the mount in frame 0 (rnea's base inputs v0, w0, dw0, a0): m/s, rad/s,
    rad/s^2 and the true acceleration m/s^2 (nu' is the body-frame derivative, so the origin's
    acceleration is v' + w x v)."""
    r0, p0 = ca.DM(np.array(veh.mount_rotation)).T, ca.DM(veh.mount_position)
    v, w, dv, dw = nu[:3], nu[3:], dnu[:3], dnu[3:]
    a = dv + ca.cross(w, v) + ca.cross(dw, p0) + ca.cross(w, ca.cross(w, p0))
    return (ca.mtimes(r0, v + ca.cross(w, p0)), ca.mtimes(r0, w), ca.mtimes(r0, dw), ca.mtimes(r0, a))


def thrust_share(veh: Vehicle, f: np.ndarray) -> np.ndarray:
    """Each thrust as a share of its limit on its side (1 = at the limit; inf: a reverse thrust asked
    of a thruster that has none, f_min = 0)."""
    lo = np.array([th.f_min for th in veh.thrusters])
    hi = np.array([th.f_max for th in veh.thrusters])
    reverse = np.divide(f, lo, out=np.full(np.shape(f), np.inf), where=lo < 0)
    return np.where(f >= 0, f / hi, reverse)


def rpy_of(quat) -> np.ndarray:
    """(roll, pitch, yaw) rad of a unit quaternion, ZYX convention."""
    w, x, y, z = quat
    return np.array([np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)),
                     np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0)),
                     np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))])
