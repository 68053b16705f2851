"""Fluid wrenches on one cylindrical link, about its joint origin, in link frame (SPEC section 2).

All wrenches are what the joint must *supply*: drag enters with ``+F_R, +M_R`` (it opposes the
motion, so the required torque grows with speed), buoyancy enters as ``+rho V g`` (it lifts the
link, so the joint holds less), added mass as ``+M_a a_p``.

Drag (paper's recurrent algorithm, without arccos): the link is a cylinder from ``origin`` along
``axis`` e_L, split into N slices of length dh = l/N evaluated at midpoints s_j = (j - 1/2) dh.
With v_s the velocity of the cylinder start, the axial part ``v_L = (v_s . e_L) e_L`` is common to
all slices; slice j's transverse velocity is ``v_p,j = u + s_j b`` with ``u = v_s - v_L`` and
``b = w x e_L``. Every slice force is a scalar times ``u + s_j b``, so the per-slice work is
scalar: a norm, the Reynolds switch and a coefficient; the vector sums are formed once per link.
"""
from __future__ import annotations

import math

import casadi as ca

from ..description.model import Fluid, Link


def buoyancy_wrench(fluid: Fluid, link: Link, g):
    """Buoyancy: the fluid pushes with -rho V g at the centre of buoyancy; joint supplies the rest."""
    f = fluid.density * link.volume * g
    return f, ca.cross(ca.DM(link.cob), f)


def point_acceleration(m, r):
    """Acceleration of a point r fixed in the link (motion m): a + dw x r + w x (w x r)."""
    return m.a + ca.cross(m.dw, r) + ca.cross(m.w, ca.cross(m.w, r))


def added_mass_wrench(link: Link, m):
    """Entrained fluid: mass matrix M_a at r_p = centre + K_A v_A, inertia T (paper's Pi_m, T_i).

    Only true accelerations act on it (no gravity)."""
    lf = link.fluid
    r_p = ca.DM(lf.added_mass_centre)
    if lf.k_a != 0.0:
        v_a = m.v + ca.cross(m.w, ca.DM(link.com))
        r_p = r_p + lf.k_a * v_a
    f = ca.mtimes(ca.DM(lf.added_mass), point_acceleration(m, r_p))
    t = ca.DM(lf.added_inertia)
    n = ca.cross(r_p, f) + ca.mtimes(t, m.dw) + ca.cross(m.w, ca.mtimes(t, m.w))
    return f, n


def threshold_speed(fluid: Fluid, length: float) -> float:
    """Speed (m/s) at which Re = rho v length / eta equals the switch threshold."""
    return fluid.re_threshold * fluid.viscosity / (fluid.density * length)


def regime_switch(speed, v_switch: float, c_lin: float, c_quad: float):
    """Drag coefficient (force / velocity): ``c_lin`` up to the threshold speed, ``c_quad speed``
    above it (the paper's hard switch at Re = re_threshold). (With continuous default coefficients
    this equals fmax(c_lin, c_quad speed), one op fewer, but C's fmax is a libm call on x86-64 and
    on the M4F and measured 50 % slower than the select.)"""
    return ca.if_else(speed <= v_switch, c_lin, c_quad * speed)


def drag_wrench(fluid: Fluid, link: Link, slices: int, v, w):
    """Axial drag, spin moment and sliced transverse drag, force and moment about origin i."""
    lf, r, l = link.fluid, link.radius, link.length
    rho, eta = fluid.density, fluid.viscosity
    e_l, origin = ca.DM(link.axis), ca.DM(link.origin)
    v_s = v + ca.cross(w, origin)
    v_axial = ca.dot(v_s, e_l)
    speed_axial = ca.fabs(v_axial)
    c_axial = regime_switch(speed_axial, threshold_speed(fluid, l), lf.k_axial * eta * l,
                            0.5 * rho * lf.cd_axial * math.pi * r ** 2)
    f_axial = c_axial * v_axial * e_l
    m_spin = lf.k_spin * eta * r * ca.dot(w, e_l) * e_l

    u = v_s - v_axial * e_l
    b = ca.cross(w, e_l)
    uu, ub, bb = ca.dot(u, u), ca.dot(u, b), ca.dot(b, b)
    dh = l / slices
    v_switch = threshold_speed(fluid, 2 * r if fluid.re_length == "diameter" else r)
    c_lin = lf.k_transverse * eta * dh
    c_quad = 0.5 * rho * lf.cd_transverse * (2 * r) * dh
    sum_c, sum_cs, sum_css = 0, 0, 0
    for j in range(slices):
        s = (j + 0.5) * dh
        # |u + s b|; fmax guards the rounding of an exact zero into a tiny negative.
        speed = ca.sqrt(ca.fmax(uu + 2 * s * ub + s * s * bb, 0))
        c = regime_switch(speed, v_switch, c_lin, c_quad)
        sum_c, sum_cs, sum_css = sum_c + c, sum_cs + c * s, sum_css + c * s * s
    f_transverse = sum_c * u + sum_cs * b
    # sum_j (origin + s_j e_L) x c_j (u + s_j b)
    m_transverse = ca.cross(origin, f_transverse) + ca.cross(e_l, sum_cs * u + sum_css * b)
    force = f_axial + f_transverse
    moment = m_transverse + ca.cross(origin, f_axial) + m_spin
    return force, moment
