"""The identification regressor: the joint torque a drive delivers, as tau0 + Y p.

What a drive delivers at the joint (drive eq. 1 moved to the output shaft, x2 = i_p qd):
``tau_m = i_p (k_m I - J x2') = rnea(q, qd, qdd; p) + i_p (k_v x2 + M_fr sign(x2))``, the load plus
the friction the model knows. With the Reynolds switch speed fixed (it depends on the density and
viscosity only), tau_m is linear in every drag coefficient, added-mass scale and friction coefficient:
``tau_m(p) = tau_m(0) + Y p`` with ``Y = d tau_m / d p`` independent of p, so least squares on Y is
exact. The density is refused: it multiplies the drag coefficients and moves the switch speed.
"""
from __future__ import annotations

import casadi as ca

from ..description.model import Arm
from ..description.parameters import DRIVE_FIELDS, FLUID_FIELDS, entries as arm_entries
from .dynamics import VEHICLE_INPUTS, _base_args, _symbols
from .parameters import apply, drive_param, symbols
from .rnea import rnea


def identifiable_entries(arm: Arm, names=None):
    """The entries a regressor is built over: ``names``, else the arm's declared runtime entries
    (fluid and drive ones), else every link's fluid fields and every drive's k_v and M_fr."""
    if names is None:
        names = tuple(n for n in arm.runtime if not n.startswith(("fluid.", "controller.")))
    if not names:
        names = tuple(f"link[{i}].fluid.{f}" for i in range(arm.n) for f in FLUID_FIELDS) if arm.has_fluid else ()
        names += tuple(f"drive[{i}].{f}" for i in range(arm.n) for f in DRIVE_FIELDS)
    bad = [n for n in names if n.startswith(("fluid.", "controller."))]
    if bad:
        raise ValueError(f"{', '.join(bad)}: not a linear coefficient of the torque (the density scales the drag "
                         "and moves the Reynolds switch; controller settings are not physics): leave it out")
    return arm_entries(arm, names=names)


def delivered_torque(arm: Arm, q, qd, qdd, base, p_arm: Arm, sign=ca.sign):
    """tau_m = rnea + i_p (k_v x2 + M_fr sign(x2)) of ``p_arm`` (the arm with p in its fields), N m | N;
    ``sign``: Coulomb friction's sign law of the motor speed x2 (the model's ``ca.sign`` unless told)."""
    i_p = drive_param(arm, "i_p")
    x2 = i_p * qd
    friction = drive_param(p_arm, "k_v") * x2 + drive_param(p_arm, "M_fr") * sign(x2)
    return rnea(p_arm, q, qd, qdd, base) + i_p * friction


def delivered_torque_function(arm: Arm, entries=None) -> ca.Function:
    """(q, qd, qdd, v0, w0, dw0, a0, p) -> tau_m, with p over ``identifiable_entries`` (always an input)."""
    entries = identifiable_entries(arm) if entries is None else entries
    q, qd, qdd, base = _symbols(arm)
    p = symbols(entries)
    tau = delivered_torque(arm, q, qd, qdd, base, apply(arm, entries, p))
    return ca.Function(f"{arm.name}_delivered_torque", [q, qd, qdd, *_base_args(base), p], [tau],
                       ["q", "qd", "qdd", *VEHICLE_INPUTS, "p"], ["tau_m"], {"cse": True})


def regressor(arm: Arm, entries=None, sign=ca.sign) -> ca.Function:
    """(q, qd, qdd, v0, w0, dw0, a0) -> (Y [n x len(p)], tau0 [n]): ``tau_m = tau0 + Y p``.

    Y is the Jacobian of the delivered torque with respect to p, evaluated at p = 0 (it does not
    depend on p: tau_m is linear in it); tau0 is what the model predicts with every identified
    coefficient at 0 (rigid body, buoyancy, rotor-free load). Units: column k of Y in the torque's
    unit per unit of entry k. ``sign``: Coulomb friction's sign law (``ca.sign``, the model's; the
    excitation design passes a smooth one, ``identification.excite``)."""
    entries = identifiable_entries(arm) if entries is None else entries
    q, qd, qdd, base = _symbols(arm)
    p = symbols(entries)
    tau = delivered_torque(arm, q, qd, qdd, base, apply(arm, entries, p), sign)
    zero = ca.DM.zeros(p.numel())
    y = ca.substitute(ca.jacobian(tau, p), p, zero)
    tau0 = ca.substitute(tau, p, zero)
    return ca.Function(f"{arm.name}_regressor", [q, qd, qdd, *_base_args(base)], [y, tau0],
                       ["q", "qd", "qdd", *VEHICLE_INPUTS], ["Y", "tau0"], {"cse": True})
