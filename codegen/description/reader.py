"""The arm-file reader: TOML -> validated ``Setup`` (arm, controller, scenario); ``load`` picks it or
the URDF reader by the file's kind.

Every error names the file, the field and the fix (``ArmFileError``); unknown keys are errors.
Files may be written in standard DH (``convention = "standard"``); link-attached vectors and
tensors are then given in the standard frame i and converted here (see ``dh``). The field list
with units, defaults and bounds is in docs/arm-file.md and in the commented default arm,
``codegen/description/arms/puma3.toml``.
"""
from __future__ import annotations

import hashlib
import json
import math
import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .dh import modified_offsets, placement, standard_to_modified
from .model import ADDED_MASS_MODELS, DRAG_METHODS, Arm, Drive, Fluid, Link, LinkFluid, freeze
from .parameters import read_runtime
from .schema import REQUIRED, Table, read_toml
from .recorded import read_log_map
from .vehicle import read_vehicle
from .settings import Setup, limits_of, check_adapt, read_controller, read_limit, read_scenario

IDENTIFIER_CHARS = set("abcdefghijklmnopqrstuvwxyz0123456789_")
NAME_MAX = 64           # characters of an arm name: a symbol prefix, and C99 guarantees 63 significant
NAME_RULE = f"a lower-case C identifier (letters, digits, _) of at most {NAME_MAX} characters, used as symbol prefix"
RE_THRESHOLD_MAX = 1e12  # Reynolds number: beyond any flow of an arm (linear drag everywhere); the finite check guards
MAX_LINKS = 32          # joints of an arm: the generated code grows with n^2 (mass matrix); real arms have < 10
MAX_SLICES = 1000       # drag-integral slices per link: code grows with it (1000: puma3 generates in ~30 s)
PAPER_DRIVE = dict(J=1e-4, R=0.2, L=0.002, k_g=35.0, i_p=100.0, k_w=0.02, k_m=0.02, k_v=0.005, M_fr=0.06)
DRIVE_UNITS = dict(J="kg m^2", R="Ohm", L="H", k_g="V/V", i_p="-", k_w="V s/rad", k_m="N m/A",
                   k_v="N m s/rad", M_fr="N m")


def read_arm_file(path) -> Setup:
    """Load and validate an arm file (TOML): the arm and the settings next to it."""
    path = Path(path)
    data, raw = read_toml(path, "arm file")
    setup = setup_from_dict(data, str(path))
    return replace(setup, arm=replace(setup.arm, sha256=hashlib.sha256(raw).hexdigest()))


def arm_from_dict(data: dict, source: str = "<dict>") -> Arm:
    return setup_from_dict(data, source).arm


def setup_from_dict(data: dict, source: str = "<dict>") -> Setup:
    top = Table(data, "", source)
    name = top.string("name")
    if not is_identifier(name):
        name = top.error("name", NAME_RULE, name, "arm")
    convention = top.string("convention", choices=("modified", "standard"))
    shared = read_shared(top)
    fluid, drive_tab = shared.fluid, shared.drive
    rows = top.tables("link")
    if len(rows) > MAX_LINKS:
        top.error("link", f"at most {MAX_LINKS} [[link]] tables (joints)", f"{len(rows)} tables")
        top.check()
    tool_std, controller, scenario, runtime, controller_runtime, vehicle, log = read_settings_keys(top, len(rows), fluid)
    top.done()
    dh = [_dh(t) for t in rows]
    frames = standard_to_modified(dh) if convention == "standard" else [np.eye(4)] * len(dh)
    links = []
    limits = [read_limit(tab.table("limit")) if tab.has("limit") else None for tab in rows]
    for i, (tab, row) in enumerate(zip(rows, dh)):
        alpha, a = modified_offsets(dh, i, convention)
        links.append(_link(tab, row, alpha, a, frames[i], fluid, drive_tab))
    tool = tuple(float(x) for x in (frames[-1] @ np.array([*tool_std, 1.0]))[:3])
    top.check()                                   # every error of the file at once
    digest = hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()
    arm = Arm(name, tuple(links), shared.gravity, shared.slices, tool, fluid, source, digest, shared.drag_method,
              runtime)
    return Setup(arm, replace(controller, runtime=controller_runtime), scenario, limits=limits_of(limits),
                 vehicle=vehicle, log=log)


# -- the top-level keys an arm file and a URDF's sidecar share (one place for both readers) --------

@dataclass(frozen=True)
class Shared:
    gravity: tuple          # m/s^2, base frame
    slices: int             # drag-integral slices per link
    drag_method: str
    fluid: Fluid | None
    drive: dict             # the [drive] defaults of every link's drive (validated here once)


def read_shared(top: Table) -> Shared:
    """gravity, slices, drag_method, [fluid] and [drive] of the top level."""
    gravity = top.vector("gravity", (0.0, 0.0, -9.81))
    slices = top.integer("slices", 10, lo=1, hi=MAX_SLICES)
    drag_method = top.string("drag_method", "closed_form", choices=DRAG_METHODS)
    fluid = read_fluid(top.table("fluid", {}))
    drive = top.table("drive", {}).data
    read_drive(Table(dict(drive), "drive", top.source, top.errors))   # the defaults, even if every link overrides
    return Shared(gravity, slices, drag_method, fluid, drive)


def read_settings_keys(top: Table, n: int, fluid: Fluid | None, joint_names: tuple[str, ...] = ()):
    """tool (m, in the last link's frame as the file gives it), [controller], [scenario],
    [parameters], [vehicle] and [log] of the top level: (tool, controller, scenario, runtime,
    controller_runtime, vehicle, log); vehicle None for a fixed base, log None without a [log] table
    (``joint_names``: the chain's, which [[log.joint]] names are checked against)."""
    tool = top.vector("tool", (0.0, 0.0, 0.0))
    controller_table = top.table("controller", {})
    controller = read_controller(controller_table)
    scenario = read_scenario(top.table("scenario", {}))
    runtime, controller_runtime = read_runtime(top.table("parameters", {}), n, fluid)
    check_adapt(controller_table, controller, runtime)
    vehicle = read_vehicle(top.table("vehicle"), fluid.density if fluid else 0.0) if top.has("vehicle") else None
    names = tuple(joint_names) or ("",) * n
    log = read_log_map(top.table("log"), names) if top.has("log") else None
    return tool, controller, scenario, runtime, controller_runtime, vehicle, log


def is_identifier(name: str) -> bool:
    return 0 < len(name) <= NAME_MAX and not name[0].isdigit() and set(name) <= IDENTIFIER_CHARS


# -- sections -------------------------------------------------------------------------------

def read_fluid(t: Table) -> Fluid | None:
    medium = t.string("medium", "water", choices=("water", "none"))
    density = t.number("density", 998.0, lo=0.0, unit="kg/m^3")
    viscosity = t.number("viscosity", 1.0e-3, lo=0.0, lo_open=True, unit="Pa s")
    threshold = t.number("re_threshold", 1.0e3, lo=0.0, lo_open=True, hi=RE_THRESHOLD_MAX)
    re_length = t.string("re_length", "diameter", choices=("diameter", "radius"))
    model = t.string("added_mass_model", "paper", choices=ADDED_MASS_MODELS)
    t.done()
    if medium == "none":
        return None
    return Fluid(density, viscosity, threshold, re_length, model)


def _dh(t: Table) -> dict:
    joint = t.string("joint", choices=("revolute", "prismatic"))
    return dict(joint=joint, d=t.number("d", 0.0, unit="m"), a=t.number("a", 0.0, unit="m"),
                alpha=t.number("alpha", 0.0, unit="rad"), theta=t.number("theta", 0.0, unit="rad"))


def _link(t, row, alpha, a, frame, fluid, drive_tab) -> Link:
    rot = frame[:3, :3]

    def point(v):
        return tuple(float(x) for x in (frame @ np.array([*v, 1.0]))[:3])

    def direction(v):
        return tuple(float(x) for x in rot @ np.array(v))

    def tensor(m):
        return freeze(rot @ np.array(m) @ rot.T)

    mass = t.number("mass", lo=0.0, unit="kg")
    com = point(t.vector("com"))
    inertia = t.matrix3("inertia")
    _check_inertia(t, inertia)
    body = read_hydro(t, fluid, drive_tab, com, None, point, direction, tensor)
    t.done()
    rotation, translation, offset = placement(row["joint"], alpha, a, row["d"], row["theta"])
    return Link(row["joint"], freeze(rotation), tuple(float(x) for x in translation), (0.0, 0.0, 1.0), offset,
                mass, com, tensor(inertia), **body)


def _same(v):
    return tuple(float(x) for x in v) if np.ndim(v) == 1 else freeze(v)


def read_hydro(t: Table, fluid, drive_tab: dict, com, cylinder=None, point=_same, direction=_same, tensor=_same):
    """One link's cylinder (radius, length, origin, axis), buoyancy (cob, volume), fluid coefficients
    and drive from its table; ``cylinder`` gives defaults for the first four (None: required)."""
    default = cylinder or {}
    radius = t.number("radius", default.get("radius", REQUIRED), lo=0.0, lo_open=True, unit="m")
    length = t.number("length", default.get("length", REQUIRED), lo=0.0, lo_open=True, unit="m")
    origin = point(t.vector("origin", default.get("origin", (0.0, 0.0, 0.0))))
    axis_raw = np.array(t.vector("axis", default.get("axis", REQUIRED)))
    if np.linalg.norm(axis_raw) < 1e-12:
        axis_raw = t.error("axis", "a non-zero direction of the cylinder axis", list(axis_raw), np.array([1.0, 0, 0]))
    axis = direction(axis_raw / np.linalg.norm(axis_raw))
    centroid = tuple(o + 0.5 * length * e for o, e in zip(origin, axis))
    cob = point(t.vector("cob")) if t.has("cob") else centroid
    volume = t.number("volume", math.pi * radius ** 2 * length, lo=0.0, unit="m^3")
    lf = read_link_fluid(t.table("fluid", {}), fluid, radius, length, np.array(axis), centroid, tensor, point)
    drive = read_drive(Table({**drive_tab, **t.table("drive", {}).data}, f"{t.path}.drive", t.source, t.errors))
    return dict(radius=radius, length=length, origin=origin, axis=axis, cob=cob, volume=volume, fluid=lf, drive=drive)


def _scaled(t, key: str, tensor):
    """``tensor`` times the link table's ``<key>_scale`` (default 1: the tensor as given or derived)."""
    scale = t.number(f"{key}_scale", 1.0, lo=0.0)
    return tensor if scale == 1.0 else freeze(scale * np.array(tensor))


def read_link_fluid(t, fluid, r, l, e_l, centroid, tensor, point) -> LinkFluid:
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
    added_mass = tensor(t.matrix3("added_mass", scalar_ok=True)) if t.has("added_mass") else freeze(m_default)
    added_inertia = (tensor(t.matrix3("added_inertia", scalar_ok=True)) if t.has("added_inertia")
                     else freeze(i_default))
    for key, m in (("added_mass", added_mass), ("added_inertia", added_inertia)):
        if t.has(key):
            _check_psd(t, key, m)
            if fluid is not None and fluid.density == 0.0 and np.abs(np.array(m)).max() > 0:
                t.error(key, "no added mass when fluid.density = 0 (no fluid): remove it or set a density",
                        [list(r) for r in m])
    # factors on the tensors (identification writes its fitted scales here: python -m codegen identify)
    added_mass, added_inertia = _scaled(t, "added_mass", added_mass), _scaled(t, "added_inertia", added_inertia)
    # default: the displaced water's centroid (the cylinder's), where potential flow puts the added mass
    centre = point(t.vector("added_mass_centre")) if t.has("added_mass_centre") else centroid
    k_a = t.number("k_a", 0.0, unit="s")
    if k_a != 0.0 and fluid is not None and fluid.added_mass_model == "kirchhoff":
        k_a = t.error("k_a", "0 with fluid.added_mass_model = \"kirchhoff\" (the 6x6 added mass acts at a point "
                             "fixed in the link): remove k_a or use the paper's model", k_a, 0.0)
    t.done()
    return LinkFluid(cd_t, cd_a, k_t, k_a_lin, k_spin, added_mass, added_inertia, centre, k_a)


def read_drive(t: Table) -> Drive:
    positive = {k: t.number(k, v, lo=0.0, lo_open=True, unit=DRIVE_UNITS[k])
                for k, v in PAPER_DRIVE.items() if k not in ("k_v", "M_fr")}
    k_v = t.number("k_v", PAPER_DRIVE["k_v"], lo=0.0, unit=DRIVE_UNITS["k_v"])
    m_fr = t.number("M_fr", PAPER_DRIVE["M_fr"], lo=0.0, unit=DRIVE_UNITS["M_fr"])
    t.done()
    return Drive(k_v=k_v, M_fr=m_fr, **positive)


# -- checks ---------------------------------------------------------------------------------

def _check_inertia(t: Table, m) -> None:
    _check_psd(t, "inertia", m)
    ev = np.linalg.eigvalsh(np.array(m))
    a, b, c = ev
    tol = 1e-9 * max(1.0, float(ev.max()))
    if a + b < c - tol:
        warnings.warn(f"{t.source}: field '{t.field('inertia')}': principal moments {ev.round(6).tolist()} "
                      "violate the triangle inequality (not a physical rigid body); kept as given",
                      stacklevel=5)


def _check_psd(t: Table, key: str, m) -> None:
    arr = np.array(m)
    if not np.allclose(arr, arr.T, rtol=0, atol=1e-12 * max(1.0, np.abs(arr).max())):
        t.error(key, "a symmetric matrix", [list(r) for r in m])
        return
    if np.linalg.eigvalsh(arr).min() < -1e-12 * max(1.0, np.abs(arr).max()):
        t.error(key, "a positive semi-definite matrix (all eigenvalues >= 0)", [list(r) for r in m])
