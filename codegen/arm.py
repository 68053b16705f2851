"""Arm description: immutable values loaded from a TOML arm file.

Internally every arm is in **modified (Craig) DH**: frame i sits on joint i's axis and moves
with link i; ``A_i^{i-1} = (RotX(alpha_{i-1}) RotZ(theta_i))^T``; origin i sits at
``(a_{i-1}, -sin(alpha_{i-1}) d_i, cos(alpha_{i-1}) d_i)`` in frame i-1. Files may be written in
standard DH (``convention = "standard"``); link-attached vectors and tensors are then given in
the standard frame i (on joint i+1's axis) and converted here by ``TransX(a_i) RotX(alpha_i)``.

Units are SI throughout: m, kg, s, rad, N, N m, Pa s. The field list with defaults and bounds
is in README.md ("Arm file") and in the commented default arm, ``codegen/arms/puma3.toml``.
"""
from __future__ import annotations

import hashlib
import json
import math
import tomllib
import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .schema import ArmFileError, Table, _freeze

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]

DEFAULT_ARM = Path(__file__).parent / "arms" / "puma3.toml"
IDENTIFIER_CHARS = set("abcdefghijklmnopqrstuvwxyz0123456789_")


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
class Controller:
    """Observer (eq. 3), SACD (eq. 6) and PID settings, identical for every drive."""
    control_period: float     # s
    k_obs: float              # 1/s, observer gain k
    g_star: float             # rad/s^2, switching gain g*
    tau_filter: float         # s, first-order low-pass time constant of g* sign(e)
    k_p: float                # V/rad
    k_i: float                # V/(rad s)
    k_d: float                # V s/rad
    pid_angle: str            # "output" (q) or "motor" (i_p q): the angle the PID acts on
    voltage_limit: float      # V, |u| clamp; math.inf for none
    load_from: str            # "reference" (q_d, qd_d, qdd_d) or "measured" (q, x2/i_p, qdd_d)


@dataclass(frozen=True)
class Scenario:
    """The paper's experiment (section 6): plant vs model mismatch and the trajectory."""
    duration: float           # s
    plant_fluid_scale: float  # -, plant drag, added mass, added inertia = scale * model's
    friction_step_time: float  # s
    friction_step_scale: float  # -, k_v and M_fr multiplied by this after the step
    friction_speed: float     # rad/s, plant Coulomb regularisation M_fr tanh(x2 / friction_speed)
    plant_substeps: int       # RK4 steps per control period
    path_origin: Vec3         # m, base-frame origin of the path frame
    amplitude: float          # m, y = amplitude sin(wavenumber x) + offset
    wavenumber: float         # rad/m
    offset: float             # m
    height: float             # m, z of the path in the path frame
    x_start: float            # m
    x_end: float              # m
    speed: float              # m/s along the path
    ramp: float               # s, smooth start from rest and stop
    settle: float             # s, errors are reported after this time


@dataclass(frozen=True)
class Arm:
    name: str
    links: tuple[Link, ...]
    gravity: Vec3             # m/s^2, base frame
    slices: int               # N, drag slices per link
    tool: Vec3                # m, gripper point in the last link frame
    fluid: Fluid | None       # None: no fluid at all (rigid-body dynamics)
    controller: Controller
    scenario: Scenario
    source: str               # file it came from
    sha256: str = ""          # of the arm file's bytes (of the canonical JSON for a dict)

    @property
    def n(self) -> int:
        return len(self.links)

    @property
    def has_fluid(self) -> bool:
        return self.fluid is not None and self.fluid.density > 0.0


def load_arm(path) -> Arm:
    """Load and validate an arm file; raises ArmFileError naming file, field and fix."""
    path = Path(path)
    try:
        raw = path.read_bytes()
        data = tomllib.loads(raw.decode("utf-8"))
    except FileNotFoundError:
        raise ArmFileError(f"{path}: no such arm file: check the path") from None
    except IsADirectoryError:
        raise ArmFileError(f"{path}: is a folder, not an arm file") from None
    except UnicodeDecodeError as exc:
        raise ArmFileError(f"{path}: not UTF-8 text: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ArmFileError(f"{path}: not valid TOML: {exc}") from None
    return replace(arm_from_dict(data, str(path)), sha256=hashlib.sha256(raw).hexdigest())


def default_arm() -> Arm:
    """The built-in 3-DOF PUMA-type arm of SPEC section 6."""
    return load_arm(DEFAULT_ARM)


def arm_from_dict(data: dict, source: str = "<dict>") -> Arm:
    top = Table(data, "", source)
    name = top.string("name")
    if not name or name[0].isdigit() or not set(name) <= IDENTIFIER_CHARS:
        raise top.fail("name", "a lower-case C identifier (letters, digits, _), used as symbol prefix", name)
    convention = top.string("convention", choices=("modified", "standard"))
    gravity = top.vector("gravity", (0.0, 0.0, -9.81))
    slices = top.integer("slices", 10, lo=1)
    fluid = _fluid(top.table("fluid", {}))
    drive_defaults = top.table("drive", {})
    drive_tab = drive_defaults.data
    rows = top.tables("link")
    tool_std = top.vector("tool", (0.0, 0.0, 0.0))
    controller = _controller(top.table("controller", {}))
    scenario = _scenario(top.table("scenario", {}))
    top.done()
    _drive(Table(dict(drive_tab), "drive", source))  # validate defaults once, even if overridden
    dh = [_dh(t) for t in rows]
    frames = _std_to_modified(dh) if convention == "standard" else [np.eye(4)] * len(dh)
    links = []
    for i, (tab, row) in enumerate(zip(rows, dh)):
        alpha, a = _modified_offsets(dh, i, convention)
        links.append(_link(tab, row, alpha, a, frames[i], fluid, drive_tab))
    tool = tuple(float(x) for x in (frames[-1] @ np.array([*tool_std, 1.0]))[:3])
    digest = hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()
    return Arm(name, tuple(links), gravity, slices, tool, fluid, controller, scenario, source, digest)


# -- sections -------------------------------------------------------------------------------

def _fluid(t: Table) -> Fluid | None:
    medium = t.string("medium", "water", choices=("water", "none"))
    density = t.number("density", 998.0, lo=0.0, unit="kg/m^3")
    viscosity = t.number("viscosity", 1.0e-3, lo=0.0, lo_open=True, unit="Pa s")
    threshold = t.number("re_threshold", 1.0e3, lo=0.0, lo_open=True)
    re_length = t.string("re_length", "diameter", choices=("diameter", "radius"))
    t.done()
    if medium == "none":
        return None
    return Fluid(density, viscosity, threshold, re_length)


def _dh(t: Table) -> dict:
    joint = t.string("joint", choices=("revolute", "prismatic"))
    return dict(joint=joint, d=t.number("d", 0.0, unit="m"), a=t.number("a", 0.0, unit="m"),
                alpha=t.number("alpha", 0.0, unit="rad"), theta=t.number("theta", 0.0, unit="rad"))


def _modified_offsets(dh, i, convention):
    """(alpha_{i-1}, a_{i-1}) of joint i in modified DH."""
    if convention == "modified":
        return dh[i]["alpha"], dh[i]["a"]
    return (dh[i - 1]["alpha"], dh[i - 1]["a"]) if i > 0 else (0.0, 0.0)


def _std_to_modified(dh) -> list[np.ndarray]:
    """Per link, the homogeneous map from standard frame i to modified frame i."""
    return [_trans_x(row["a"]) @ _rot_x4(row["alpha"]) for row in dh]


def _link(t, row, alpha, a, frame, fluid, drive_tab) -> Link:
    rot = frame[:3, :3]

    def point(v):
        return tuple(float(x) for x in (frame @ np.array([*v, 1.0]))[:3])

    def direction(v):
        return tuple(float(x) for x in rot @ np.array(v))

    def tensor(m):
        return _freeze(rot @ np.array(m) @ rot.T)

    mass = t.number("mass", lo=0.0, unit="kg")
    com = point(t.vector("com"))
    inertia = t.matrix3("inertia")
    _check_inertia(t, inertia)
    radius = t.number("radius", lo=0.0, lo_open=True, unit="m")
    length = t.number("length", lo=0.0, lo_open=True, unit="m")
    origin = point(t.vector("origin", (0.0, 0.0, 0.0)))
    axis_raw = np.array(t.vector("axis"))
    if np.linalg.norm(axis_raw) < 1e-12:
        raise t.fail("axis", "a non-zero direction of the cylinder axis", list(axis_raw))
    axis = direction(axis_raw / np.linalg.norm(axis_raw))
    centroid = tuple(o + 0.5 * length * e for o, e in zip(origin, axis))
    cob = point(t.vector("cob")) if t.has("cob") else centroid
    volume = t.number("volume", math.pi * radius ** 2 * length, lo=0.0, unit="m^3")
    lf = _link_fluid(t.table("fluid", {}), fluid, radius, length, np.array(axis), com, tensor, point)
    drive = _drive(Table({**drive_tab, **t.table("drive", {}).data}, f"{t.path}.drive", t.source))
    t.done()
    return Link(row["joint"], alpha, a, row["d"], row["theta"], mass, com, tensor(inertia), radius,
                length, origin, axis, cob, volume, lf, drive)


def _link_fluid(t, fluid, r, l, e_l, com, tensor, point) -> LinkFluid:
    rho = fluid.density if fluid else 0.0
    cd_t = t.number("cd_transverse", 1.1, lo=0.0)
    cd_a = t.number("cd_axial", 0.85, lo=0.0)
    # Linear coefficients default to continuity with the quadratic law at the threshold.
    re_t, d_t = (fluid.re_threshold, (2 * r if fluid.re_length == "diameter" else r)) if fluid else (1e3, 2 * r)
    k_t = t.number("k_transverse", 0.5 * cd_t * re_t * (2 * r) / d_t, lo=0.0)
    k_a_lin = t.number("k_axial", 0.5 * cd_a * re_t * math.pi * r ** 2 / l ** 2, lo=0.0)
    k_spin = t.number("k_spin", 4.0 * math.pi * r * l, lo=0.0, unit="m^2")
    transverse = rho * math.pi * r ** 2 * l
    m_default = transverse * (np.eye(3) - np.outer(e_l, e_l))
    i_default = transverse * l ** 2 / 12.0 * (np.eye(3) - np.outer(e_l, e_l))
    added_mass = tensor(t.matrix3("added_mass", scalar_ok=True)) if t.has("added_mass") else _freeze(m_default)
    added_inertia = (tensor(t.matrix3("added_inertia", scalar_ok=True)) if t.has("added_inertia")
                     else _freeze(i_default))
    for key, m in (("added_mass", added_mass), ("added_inertia", added_inertia)):
        if t.has(key):
            _check_psd(t, key, m)
            if fluid is not None and fluid.density == 0.0 and np.abs(np.array(m)).max() > 0:
                raise t.fail(key, "no added mass when fluid.density = 0 (no fluid): remove it or set a density",
                             [list(r) for r in m])
    centre = point(t.vector("added_mass_centre")) if t.has("added_mass_centre") else com
    k_a = t.number("k_a", 0.0, unit="s")
    t.done()
    return LinkFluid(cd_t, cd_a, k_t, k_a_lin, k_spin, added_mass, added_inertia, centre, k_a)


PAPER_DRIVE = dict(J=1e-4, R=0.2, L=0.002, k_g=35.0, i_p=100.0, k_w=0.02, k_m=0.02, k_v=0.005, M_fr=0.06)
DRIVE_UNITS = dict(J="kg m^2", R="Ohm", L="H", k_g="V/V", i_p="-", k_w="V s/rad", k_m="N m/A",
                   k_v="N m s/rad", M_fr="N m")


def _drive(t: Table) -> Drive:
    positive = {k: t.number(k, v, lo=0.0, lo_open=True, unit=DRIVE_UNITS[k])
                for k, v in PAPER_DRIVE.items() if k not in ("k_v", "M_fr")}
    k_v = t.number("k_v", PAPER_DRIVE["k_v"], lo=0.0, unit=DRIVE_UNITS["k_v"])
    m_fr = t.number("M_fr", PAPER_DRIVE["M_fr"], lo=0.0, unit=DRIVE_UNITS["M_fr"])
    t.done()
    return Drive(k_v=k_v, M_fr=m_fr, **positive)


def _controller(t: Table) -> Controller:
    c = Controller(
        control_period=t.number("control_period", 1e-4, lo=0.0, lo_open=True, unit="s"),
        k_obs=t.number("k_obs", 10.0, lo=0.0, unit="1/s"),
        g_star=t.number("g_star", 7000.0, lo=0.0, lo_open=True, unit="rad/s^2"),
        tau_filter=t.number("tau_filter", 5e-3, lo=0.0, lo_open=True, unit="s"),
        k_p=t.number("k_p", 10.0, lo=0.0, unit="V/rad"),
        k_i=t.number("k_i", 0.01, lo=0.0, unit="V/(rad s)"),
        k_d=t.number("k_d", 0.4, lo=0.0, unit="V s/rad"),
        pid_angle=t.string("pid_angle", "output", choices=("output", "motor")),
        voltage_limit=t.number("voltage_limit", math.inf, lo=0.0, lo_open=True, unit="V")
        if t.has("voltage_limit") else math.inf,
        load_from=t.string("load_from", "reference", choices=("reference", "measured")),
    )
    t.done()
    if c.tau_filter < c.control_period:
        raise t.fail("tau_filter", f"a time constant >= controller.control_period ({c.control_period:g} s)",
                     c.tau_filter)
    return c


def _scenario(t: Table) -> Scenario:
    s = Scenario(
        duration=t.number("duration", 2.6, lo=0.0, lo_open=True, unit="s"),
        plant_fluid_scale=t.number("plant_fluid_scale", 1.2, lo=0.0),
        friction_step_time=t.number("friction_step_time", 2.0, lo=0.0, unit="s"),
        friction_step_scale=t.number("friction_step_scale", 1.2, lo=0.0),
        friction_speed=t.number("friction_speed", 1.0, lo=0.0, lo_open=True, unit="rad/s"),
        plant_substeps=t.integer("plant_substeps", 1, lo=1),
        path_origin=t.vector("path_origin", (0.0, 0.0, 0.67183)),
        amplitude=t.number("amplitude", 0.05, unit="m"),
        wavenumber=t.number("wavenumber", 10.0, unit="rad/m"),
        offset=t.number("offset", 0.5, unit="m"),
        height=t.number("height", 0.01, unit="m"),
        x_start=t.number("x_start", -0.6, unit="m"),
        x_end=t.number("x_end", 0.6, unit="m"),
        speed=t.number("speed", 0.6, lo=0.0, lo_open=True, unit="m/s"),
        ramp=t.number("ramp", 0.3, lo=0.0, lo_open=True, unit="s"),
        settle=t.number("settle", 0.3, lo=0.0, unit="s"),
    )
    t.done()
    return s


# -- checks and small geometry ------------------------------------------------------------

def _check_inertia(t: Table, m) -> None:
    _check_psd(t, "inertia", m)
    ev = np.linalg.eigvalsh(np.array(m))
    a, b, c = ev
    tol = 1e-9 * max(1.0, float(ev.max()))
    if a + b < c - tol:
        warnings.warn(f"{t.source}: field '{t.field('inertia')}': principal moments {ev.round(6).tolist()} "
                      "violate the triangle inequality (not a physical rigid body); kept as given",
                      stacklevel=4)


def _check_psd(t: Table, key: str, m) -> None:
    arr = np.array(m)
    if not np.allclose(arr, arr.T, rtol=0, atol=1e-12 * max(1.0, np.abs(arr).max())):
        raise t.fail(key, "a symmetric matrix", [list(r) for r in m])
    if np.linalg.eigvalsh(arr).min() < -1e-12 * max(1.0, np.abs(arr).max()):
        raise t.fail(key, "a positive semi-definite matrix (all eigenvalues >= 0)", [list(r) for r in m])


def _exact(x: float) -> float:
    """cos/sin of a multiple of pi/2 as exact 0/+-1 (6e-17 is not 0 to the symbolic model)."""
    r = round(x)
    return float(r) if abs(x - r) < 1e-15 else x


def _rot_x4(alpha: float) -> np.ndarray:
    c, s = _exact(math.cos(alpha)), _exact(math.sin(alpha))
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _trans_x(a: float) -> np.ndarray:
    m = np.eye(4)
    m[0, 3] = a
    return m


def without_fluid(arm: Arm) -> Arm:
    """The same arm in vacuum: every fluid term removed (rigid-body dynamics)."""
    return replace(arm, fluid=None)


def scaled_fluid(arm: Arm, scale: float) -> Arm:
    """The arm with drag coefficients, added masses and added inertias times ``scale``."""
    def one(lf: LinkFluid) -> LinkFluid:
        mul = lambda m: _freeze(scale * np.array(m))  # noqa: E731
        return replace(lf, cd_transverse=scale * lf.cd_transverse, cd_axial=scale * lf.cd_axial,
                       k_transverse=scale * lf.k_transverse, k_axial=scale * lf.k_axial,
                       k_spin=scale * lf.k_spin, added_mass=mul(lf.added_mass),
                       added_inertia=mul(lf.added_inertia))
    return replace(arm, links=tuple(replace(l, fluid=one(l.fluid)) for l in arm.links))
