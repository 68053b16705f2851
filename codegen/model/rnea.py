"""Recursive Newton-Euler inverse dynamics of an arm in water (paper section 3, SPEC section 2).

Forward pass (base to tip): angular velocity ``w_i``, angular acceleration ``dw_i``, joint-origin
linear velocity ``v_i`` and acceleration ``a_i``, gravity ``g_i``, all in frame i.
Backward pass (tip to base): the wrench ``F_i, M_i`` joint i must transmit, about origin i in
frame i; the joint torque is ``M_i(3)`` (revolute) or the force ``F_i(3)`` (prismatic).

Gravity and buoyancy are forces (weight ``m g`` at the centre of mass, buoyancy ``-rho V g`` at the
centre of buoyancy), so only true accelerations act on the added fluid mass. The base (vehicle)
motion ``v0, w0, dw0, a0`` is given in frame 0; ``a0`` is the true linear acceleration of the base
origin (gravity is not folded into it).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..description.dh import exact
from ..description.model import Arm, Link
from . import fluid as fl

E_Z = ca.DM([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class Base:
    """Vehicle motion at the arm's base, frame 0: m/s, rad/s, rad/s^2, m/s^2."""
    v0: ca.SX
    w0: ca.SX
    dw0: ca.SX
    a0: ca.SX


@dataclass(frozen=True)
class LinkMotion:
    """Forward-pass result for link i, in frame i."""
    w: ca.SX      # rad/s
    dw: ca.SX     # rad/s^2
    v: ca.SX      # m/s, joint-origin velocity
    a: ca.SX      # m/s^2, joint-origin acceleration
    g: ca.SX | None   # m/s^2, gravity (None when folded into the base acceleration)


def joint_transform(link: Link, q_i):
    """A_i^{i-1} (rotates frame i-1 vectors into frame i) and origin i in frame i-1."""
    ca_, sa = exact(math.cos(link.alpha)), exact(math.sin(link.alpha))
    if link.joint == "revolute":
        ct, st, d = ca.cos(q_i + link.theta), ca.sin(q_i + link.theta), link.d
    else:
        ct, st, d = exact(math.cos(link.theta)), exact(math.sin(link.theta)), q_i + link.d
    rot = ca.vertcat(ca.horzcat(ct, -st, 0),            # RotX(alpha) RotZ(theta): frame i in i-1
                     ca.horzcat(ca_ * st, ca_ * ct, -sa),
                     ca.horzcat(sa * st, sa * ct, ca_))
    origin = ca.vertcat(link.a, -sa * d, ca_ * d)
    return rot.T, origin


def forward_pass(arm: Arm, q, qd, qdd, base: Base, gravity):
    """Per-link motion, base to tip. Returns (motions, A_i^{i-1} list, origin i in frame i-1 list).
    ``gravity=None``: gravity is already folded into ``base.a0`` and not propagated."""
    w, dw, v, a, g = base.w0, base.dw0, base.v0, base.a0, gravity
    motions, rots, origins = [], [], []
    for i, link in enumerate(arm.links):
        rot, p = joint_transform(link, q[i])
        w_in = ca.mtimes(rot, w)
        a_new = ca.mtimes(rot, a + ca.cross(dw, p) + ca.cross(w, ca.cross(w, p)))
        v_new = ca.mtimes(rot, v + ca.cross(w, p))
        if link.joint == "revolute":
            dw = ca.mtimes(rot, dw) + ca.cross(w_in, E_Z * qd[i]) + E_Z * qdd[i]
            w = w_in + E_Z * qd[i]
        else:
            dw = ca.mtimes(rot, dw)
            w = w_in
            a_new = a_new + 2 * qd[i] * ca.cross(w, E_Z) + E_Z * qdd[i]
            v_new = v_new + E_Z * qd[i]
        v, a, g = v_new, a_new, (None if g is None else ca.mtimes(rot, g))
        motions.append(LinkMotion(w, dw, v, a, g))
        rots.append(rot)
        origins.append(p)
    return motions, rots, origins


def rigid_wrench(link: Link, m: LinkMotion):
    """Force and moment (about origin i) the joint supplies to move the link's own mass and hold
    its weight. With the first moment h = m c and the inertia about the origin
    I_o = I_c + m (|c|^2 1 - c c^T): f = m (a - g) + dw x h + w x (w x h),
    n = I_o dw + w x (I_o w) + h x (a - g)."""
    c = np.array(link.com)
    h = ca.DM(link.mass * c)
    i_o = ca.DM(np.array(link.inertia) + link.mass * (c @ c * np.eye(3) - np.outer(c, c)))
    a = m.a if m.g is None else m.a - m.g
    f = link.mass * a + ca.cross(m.dw, h) + ca.cross(m.w, ca.cross(m.w, h))
    n = ca.mtimes(i_o, m.dw) + ca.cross(m.w, ca.mtimes(i_o, m.w)) + ca.cross(h, a)
    return f, n


def link_wrench(arm: Arm, link: Link, m: LinkMotion):
    """Everything acting on one link: rigid body, plus buoyancy, added mass and drag in water."""
    f, n = rigid_wrench(link, m)
    if arm.has_fluid:
        for df, dn in (fl.buoyancy_wrench(arm.fluid, link, m.g),
                       fl.added_mass_wrench(link, m),
                       fl.drag_wrench(arm.fluid, link, arm.slices, m.v, m.w)):
            f, n = f + df, n + dn
    return f, n


def backward_pass(arm: Arm, motions, rots, origins):
    """Joint torques (N m) / forces (N), tip to base."""
    n_links = arm.n
    force, moment = ca.SX.zeros(3), ca.SX.zeros(3)
    tau = [None] * n_links
    for i in reversed(range(n_links)):
        f, n = link_wrench(arm, arm.links[i], motions[i])
        if i + 1 < n_links:
            f_child = ca.mtimes(rots[i + 1].T, force)        # A_i^{i+1} F_{i+1}
            moment = ca.mtimes(rots[i + 1].T, moment) + ca.cross(origins[i + 1], f_child) + n
            force = f_child + f
        else:
            force, moment = f, n
        tau[i] = moment[2] if arm.links[i].joint == "revolute" else force[2]
    return ca.vertcat(*tau)


def rnea(arm: Arm, q, qd, qdd, base: Base | None = None):
    """Inverse dynamics tau(q, qd, qdd; base), CasADi SX expression of size n.

    Without fluid, gravity is folded into the base acceleration (a0 - g, the classical RNEA
    trick: one propagation fewer); in water the true accelerations are needed by the added mass
    and gravity is propagated as a vector."""
    if base is None:
        base = Base(*(ca.SX.zeros(3) for _ in range(4)))
    if arm.has_fluid:
        motions, rots, origins = forward_pass(arm, q, qd, qdd, base, ca.DM(arm.gravity))
    else:
        folded = Base(base.v0, base.w0, base.dw0, base.a0 - ca.DM(arm.gravity))
        motions, rots, origins = forward_pass(arm, q, qd, qdd, folded, None)
    return backward_pass(arm, motions, rots, origins)


def forward_kinematics(arm: Arm, q):
    """Base-frame position (m) of the gripper point ``arm.tool``, SX of size 3."""
    rot_base, pos = ca.SX.eye(3), ca.SX.zeros(3)
    for i, link in enumerate(arm.links):
        rot, p = joint_transform(link, q[i])
        pos = pos + ca.mtimes(rot_base, p)
        rot_base = ca.mtimes(rot_base, rot.T)
    return pos + ca.mtimes(rot_base, ca.DM(arm.tool))
