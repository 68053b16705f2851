"""The arm as immutable values: links, joints, fluid, drives (no file reading here).

Every joint is a fixed placement in its parent's frame (a rotation and a translation, as Pinocchio and
URDF describe it) followed by the joint's own motion about or along a unit axis of its frame: frame
i moves with link i and ``A_i^{i-1} = (R_i Rot(axis_i, q_i + offset_i))^T``; origin i is
``p_i (+ R_i axis_i (q_i + offset_i) for a prismatic joint)`` in frame i-1. Denavit-Hartenberg
files are converted to placements at load (``dh``). Units are SI: m, kg, s, rad, N, N m, Pa s.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

Vec3 = tuple[float, float, float]
# the transverse drag integral along a link: exact (closed form) or the paper's N midpoint slices
DRAG_METHODS = ("closed_form", "slices")
# added mass: the paper's M_a at r_p plus T about it, or Kirchhoff's 6x6 with its Coriolis terms
ADDED_MASS_MODELS = ("paper", "kirchhoff")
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
    added_mass_model: str = "paper"   # "paper" (M_a at r_p, T about it) or "kirchhoff" (6x6, energy-conserving)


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
    added_mass_centre: Vec3   # m, link frame (default: the cylinder's centroid; the paper: the centre of mass)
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
    """One joint and the link it moves; vectors and tensors in link frame i (the joint's frame)."""
    joint: str                # "revolute" or "prismatic"
    rotation: Mat3            # -, R_i: frame i (at q = -offset) in frame i-1
    translation: Vec3         # m, p_i: origin i (at q = -offset) in frame i-1
    joint_axis: Vec3          # unit axis of the joint's motion, frame i
    offset: float             # rad | m, added to q (DH theta of a revolute, d of a prismatic joint)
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
    slices: int               # N, drag slices per link (drag_method "slices")
    tool: Vec3                # m, gripper point in the last link frame
    fluid: Fluid | None       # None: no fluid at all (rigid-body dynamics)
    source: str               # file it came from
    sha256: str = ""          # of the arm file's bytes (of the canonical JSON for a dict)
    drag_method: str = "closed_form"   # transverse drag integral: "closed_form" (exact to ~1e-8, ~1e-6 in float) or the paper's "slices"
    runtime: tuple[str, ...] = ()      # entries of the runtime parameter vector p (description.parameters)

    @property
    def n(self) -> int:
        return len(self.links)

    @property
    def has_fluid(self) -> bool:
        # a runtime density (a CasADi symbol, declared only where the file's density is > 0) counts
        density = None if self.fluid is None else self.fluid.density
        return density is not None and (not isinstance(density, (int, float)) or density > 0.0)

    @property
    def prismatic(self) -> tuple[bool, ...]:
        return tuple(link.joint == "prismatic" for link in self.links)


def rotation_about(axis, angle: float) -> np.ndarray:
    """Rodrigues: the 3x3 rotation by ``angle`` (rad) about the unit ``axis``."""
    e = np.array(axis, dtype=float)
    k = np.array([[0, -e[2], e[1]], [e[2], 0, -e[0]], [-e[1], e[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def placement_at_zero(link: Link) -> tuple[np.ndarray, np.ndarray]:
    """Rotation and translation of frame i in frame i-1 at q_i = 0 (the offset applied)."""
    r0, p0 = np.array(link.rotation), np.array(link.translation)
    if link.joint == "revolute":
        return r0 @ rotation_about(link.joint_axis, link.offset), p0
    return r0, p0 + r0 @ np.array(link.joint_axis) * link.offset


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
