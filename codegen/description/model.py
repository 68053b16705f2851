"""The arm as immutable values: links, joints, fluid, drives (no file reading here).

Internally every arm is in **modified (Craig) DH**: frame i sits on joint i's axis and moves
with link i; ``A_i^{i-1} = (RotX(alpha_{i-1}) RotZ(theta_i))^T``; origin i sits at
``(a_{i-1}, -sin(alpha_{i-1}) d_i, cos(alpha_{i-1}) d_i)`` in frame i-1. Units are SI: m, kg,
s, rad, N, N m, Pa s.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]


def freeze(m) -> Mat3:
    """A 3x3 array as nested tuples of floats (hashable, immutable)."""
    return tuple(tuple(float(x) for x in row) for row in np.asarray(m))


@dataclass(frozen=True)
class Fluid:
    """The surrounding fluid (water by default)."""
    density: float            # rho, kg/m^3
    viscosity: float          # eta, dynamic viscosity, Pa s
    re_threshold: float       # Reynolds number of the linear/quadratic switch (paper: 1e3)
    re_length: str            # transverse characteristic length: "diameter" (2 r) or "radius"


@dataclass(frozen=True)
class LinkFluid:
    """Per-link fluid coefficients. Drag forces, per slice of length dh or per link of length l:
    linear transverse ``k_transverse eta dh v_p``, quadratic transverse
    ``1/2 rho cd_transverse (2 r dh) |v_p| v_p``, linear axial ``k_axial eta l v_L``, quadratic
    axial ``1/2 rho cd_axial (pi r^2) |v_L| v_L``, spin moment ``k_spin eta r w_L``."""
    cd_transverse: float      # -, on projected area 2 r dh
    cd_axial: float           # -, on end area pi r^2
    k_transverse: float       # -, linear transverse drag per unit length / eta
    k_axial: float            # -, linear axial drag per unit length / eta
    k_spin: float             # m^2, spin moment coefficient
    added_mass: Mat3          # kg, in link frame (anisotropic; scalar * I is the paper's case)
    added_inertia: Mat3       # kg m^2, about the added-mass centre, link frame
    added_mass_centre: Vec3   # m, link frame (paper: the centre of mass)
    k_a: float                # s, r_p = added_mass_centre + k_a * v_A (paper's K_A, default 0)


@dataclass(frozen=True)
class Drive:
    """DC drive of one joint, paper eq. (1); motor-side quantities."""
    J: float      # kg m^2, rotor + gearbox inertia at the rotor
    R: float      # Ohm, armature resistance
    L: float      # H, armature inductance
    k_g: float    # V/V, amplifier gain (printed k_y)
    i_p: float    # -, gear ratio (q' = x2 / i_p)
    k_w: float    # V s/rad, back-EMF constant
    k_m: float    # N m/A, torque constant
    k_v: float    # N m s/rad, viscous friction at the rotor
    M_fr: float   # N m, Coulomb friction at the rotor


@dataclass(frozen=True)
class Link:
    """One joint and the link it moves (modified DH, link frame i)."""
    joint: str                # "revolute" or "prismatic"
    alpha: float              # rad, alpha_{i-1}
    a: float                  # m, a_{i-1}
    d: float                  # m, offset along z_i (prismatic: added to q)
    theta: float              # rad, offset about z_i (revolute: added to q)
    mass: float               # kg
    com: Vec3                 # m, centre of mass
    inertia: Mat3             # kg m^2, about the centre of mass
    radius: float             # m, cylinder radius r_i
    length: float             # m, cylinder length l_i
    origin: Vec3              # m, cylinder start point
    axis: Vec3                # unit cylinder axis e_L
    cob: Vec3                 # m, centre of buoyancy
    volume: float             # m^3, displaced volume (buoyancy = rho * volume)
    fluid: LinkFluid
    drive: Drive


@dataclass(frozen=True)
class Arm:
    name: str
    links: tuple[Link, ...]
    gravity: Vec3             # m/s^2, base frame
    slices: int               # N, drag slices per link
    tool: Vec3                # m, gripper point in the last link frame
    fluid: Fluid | None       # None: no fluid at all (rigid-body dynamics)
    source: str               # file it came from
    sha256: str = ""          # of the arm file's bytes (of the canonical JSON for a dict)

    @property
    def n(self) -> int:
        return len(self.links)

    @property
    def has_fluid(self) -> bool:
        return self.fluid is not None and self.fluid.density > 0.0

    @property
    def prismatic(self) -> tuple[bool, ...]:
        return tuple(link.joint == "prismatic" for link in self.links)


def without_fluid(arm: Arm) -> Arm:
    """The same arm in vacuum: every fluid term removed (rigid-body dynamics)."""
    return replace(arm, fluid=None)


def scaled_fluid(arm: Arm, scale: float) -> Arm:
    """The arm with drag coefficients, added masses and added inertias times ``scale``."""
    def one(lf: LinkFluid) -> LinkFluid:
        return replace(lf, cd_transverse=scale * lf.cd_transverse, cd_axial=scale * lf.cd_axial,
                       k_transverse=scale * lf.k_transverse, k_axial=scale * lf.k_axial,
                       k_spin=scale * lf.k_spin, added_mass=freeze(scale * np.array(lf.added_mass)),
                       added_inertia=freeze(scale * np.array(lf.added_inertia)))
    return replace(arm, links=tuple(replace(l, fluid=one(l.fluid)) for l in arm.links))


def joint_units(link: Link) -> tuple[str, str, str]:
    """Units of the joint's position, velocity and acceleration."""
    return ("m", "m/s", "m/s^2") if link.joint == "prismatic" else ("rad", "rad/s", "rad/s^2")
