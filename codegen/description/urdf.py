"""URDF arms: a serial chain of a URDF (with yourdfpy, a maintained URDF parser) and a hydrodynamic
sidecar TOML -> the same ``Setup`` an arm file gives.

Chain: the sidecar's ``[chain] base``/``tip`` pick it; without them a URDF whose movable joints form
one path is taken whole, and a tree is refused with its possible tips. Joints outside the chain are
locked (at 0 or at ``[chain] lock``) and the links they carry stay on as fixed masses, merged into
the chain link that carries them; fixed joints are merged likewise, inertia combined exactly.
Mimic and floating joints in the chain are refused. Link frame i is the URDF frame of the chain's
i-th moving link (its joint's frame); joint i's placement is the product of the URDF origins from
link i-1's frame, through fixed and locked joints, to joint i.

Sidecar: the arm file's ``[fluid]``, ``[drive]``, ``[controller]``, ``[scenario]`` sections, top-level
``name``, ``gravity``, ``slices``, ``tool`` (gripper point in the tip link's frame, default its origin),
and ``[link.<URDF link name>]`` tables with the cylinder, buoyancy, coefficients and drive of the
arm-file links (all optional). A link without a cylinder gets one derived from its collision
geometry (``geometry``), recorded in ``Setup``'s derived table so that it can be printed and written.
"""
from __future__ import annotations

import hashlib
import logging
import math
import warnings
from collections import Counter
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..extras import require
from .geometry import Shape, enclosing_cylinder
from .model import Arm, Link, freeze, rotation_about
from .reader import (IDENTIFIER_CHARS, MAX_LINKS, NAME_RULE, _check_inertia, is_identifier, read_hydro,
                     read_settings_keys, read_shared)
from .schema import MAX_MAGNITUDE, MIN_POSITIVE, ArmFileError, Table, _short, clip, read_toml
from .settings import JointLimit, Setup, limits_of, read_limit

MOVABLE = ("revolute", "continuous", "prismatic")
URDF_NAME_MAX = 256     # characters of a link or joint name (they appear in messages and sidecar keys)


@dataclass(frozen=True)
class _Body:
    mass: float
    com: np.ndarray          # m, in the frame it is expressed in
    inertia: np.ndarray      # kg m^2 about com

    def moved(self, transform: np.ndarray) -> "_Body":
        r, p = transform[:3, :3], transform[:3, 3]
        return _Body(self.mass, r @ self.com + p, r @ self.inertia @ r.T)


def _merge(a: _Body, b: _Body) -> _Body:
    """Two rigid bodies in one frame as one: total mass, common centre, inertia by parallel axes."""
    m = a.mass + b.mass
    if m == 0.0:
        return _Body(0.0, np.zeros(3), a.inertia + b.inertia)
    c = (a.mass * a.com + b.mass * b.com) / m

    def shifted(body):
        d = body.com - c
        return body.inertia + body.mass * (d @ d * np.eye(3) - np.outer(d, d))
    return _Body(m, c, shifted(a) + shifted(b))


def _transform(origin) -> np.ndarray:
    return np.eye(4) if origin is None else np.array(origin, dtype=float)


def _joint_motion(joint, value: float) -> np.ndarray:
    """The transform a locked joint adds at its lock value."""
    t = np.eye(4)
    if joint.type in ("revolute", "continuous"):
        t[:3, :3] = rotation_about(_unit_axis(joint, "the URDF"), value)
    elif joint.type == "prismatic":
        t[:3, 3] = _unit_axis(joint, "the URDF") * value
    return t


def package_root(urdf_path: Path) -> Path:
    """The folder meshes must stay in: the nearest folder above the URDF with a ROS package.xml, else
    the URDF's own folder."""
    folder = urdf_path.resolve().parent
    return next((f for f in (folder, *folder.parents) if (f / "package.xml").is_file()), folder)


def _resolver(urdf_path: Path):
    """package://PKG/rest -> a file: PKG is a folder above the URDF, or inside one (ROS layout). A
    relative path is relative to the URDF. The file must lie inside the package (PKG's folder, or
    ``package_root``): ``../`` out of it and absolute paths are refused."""
    def inside(candidate: Path, root: Path, name: str) -> str:
        if not candidate.resolve().is_relative_to(root.resolve()):
            raise ArmFileError(f"mesh '{clip(name, 200)}' leaves its package folder {root}: give a path inside it")
        return str(candidate)

    def resolve(name: str) -> str:
        if not name.startswith("package://"):
            if "://" in name or Path(name).is_absolute():
                raise ArmFileError(f"mesh '{clip(name, 200)}': an absolute path or URL is not followed; give it "
                                   "relative to the URDF or as package://PACKAGE/path")
            return inside(urdf_path.parent / name, package_root(urdf_path), name)
        package, _, rest = name[len("package://"):].partition("/")
        for folder in urdf_path.resolve().parents:
            for root in ([folder] if folder.name == package else []) + [folder / package]:
                if (root / rest).exists():
                    return inside(root / rest, root, name)
        return name
    return resolve


def _parse(path: Path):
    yourdfpy = require("yourdfpy", "urdf", f"{path}: reading a URDF")
    if not path.is_file():
        raise ArmFileError(f"{path}: no such URDF file: check the path")
    log = logging.getLogger("yourdfpy")
    level, log.level = log.level, logging.CRITICAL       # its parser retries print noise; errors are ours
    try:
        return yourdfpy.URDF.load(str(path), load_meshes=False, build_scene_graph=False,
                                  load_collision_meshes=False, filename_handler=_resolver(path))
    except KeyError as exc:                           # yourdfpy: an element without a required attribute
        raise ArmFileError(f"{path}: not a valid URDF: the attribute {exc} of an element is missing") from None
    except Exception as exc:                          # yourdfpy raises lxml and its own errors
        raise ArmFileError(f"{path}: not a valid URDF: {clip(str(exc), 300)}") from None
    finally:
        log.setLevel(level)


def _check_urdf(robot, source: str) -> None:
    """The URDF's structure, before anything is computed from it: names unique and of bounded
    length, joints between existing links forming one tree. The numbers are checked once the chain
    is known (``_check_numbers``)."""
    errors: list[str] = []
    top = Table({}, "", source, errors)
    _check_tree(robot, source, errors)
    top.check()


def _check_numbers(robot, source: str, used_links: set, used_joints: set, chain: str) -> list[str]:
    """Every number of the links and joints the arm is made of finite and within the arm file's
    bounds (schema: MAX_MAGNITUDE), masses and inertias as the arm file requires: errors. The same
    defects in links and joints outside the chain (they do not move with the arm, and nothing is
    computed from them) are one warning. Returns the errors."""
    errors: list[str] = []
    outside: list[str] = []
    for link in robot.links:
        used = link.name in used_links
        found = errors if used else outside
        with warnings.catch_warnings():
            if not used:
                warnings.simplefilter("ignore")     # e.g. the triangle inequality of a sensor's inertia
            _check_inertial(link, source, found)
        for k, c in enumerate(link.collisions):
            _check_geometry(c, f"link '{link.name}' collision {k + 1}", source, found)
    for j in robot.joints:
        found = errors if j.name in used_joints else outside
        if not _finite_transform(j.origin):
            found.append(f"{source}: joint '{j.name}' <origin>: expected finite xyz and rpy of magnitude <= "
                         f"{MAX_MAGNITUDE:g}")
        if j.axis is not None and not _bounded(j.axis, 3):
            found.append(f"{source}: joint '{j.name}' <axis xyz>: expected 3 finite numbers of magnitude <= "
                         f"{MAX_MAGNITUDE:g}, got {clip(str(np.asarray(j.axis).tolist()), 200)}")
    if outside:
        first = outside[0].removeprefix(f"{source}: ")
        warnings.warn(f"{source}: {len(outside)} defect{'s' if len(outside) > 1 else ''} in links or joints outside "
                      f"the chain {chain} (ignored: they do not move with the arm), the first: {clip(first, 300)}",
                      stacklevel=3)
    return errors


def _used(robot, moving, base: str) -> tuple[set, set]:
    """The links the arm is made of (the chain's moving links and what is fixed or locked to them)
    and the joints its geometry is computed from (those, and the joints from the base to the first
    moving joint)."""
    children: dict[str, list] = {}
    for j in robot.joints:
        children.setdefault(j.parent, []).append(j)
    chain_children = {j.child for j in moving}
    links, joints, todo = set(), set(), [j.child for j in moving]
    while todo:
        link = todo.pop()
        links.add(link)
        for j in children.get(link, []):
            joints.add(j.name)
            if j.child not in chain_children:
                todo.append(j.child)
    parent_joint = {j.child: j for j in robot.joints}
    link = moving[0].child
    while link != base:
        joints.add(parent_joint[link].name)
        link = parent_joint[link].parent
    return links, joints


def _bounded(values, size: int | None = None, lo: float | None = None) -> bool:
    arr = np.asarray(values, dtype=float).ravel()
    return ((size is None or arr.size == size) and arr.size > 0 and bool(np.all(np.isfinite(arr)))
            and bool(np.all(np.abs(arr) <= MAX_MAGNITUDE)) and (lo is None or bool(np.all(arr >= lo))))


def _finite_transform(origin) -> bool:
    return origin is None or (bool(np.all(np.isfinite(origin))) and _bounded(np.asarray(origin)[:3, 3]))


def _check_tree(robot, source: str, errors: list) -> None:
    links = [l.name for l in robot.links]
    for kind, names in (("link", links), ("joint", [j.name for j in robot.joints])):
        long = [n for n in names if len(n) > URDF_NAME_MAX]
        if long:
            errors.append(f"{source}: a {kind} name of {len(long[0])} characters: at most {URDF_NAME_MAX}")
            return                                   # the names below would make long messages
        twice = sorted(n for n, count in Counter(names).items() if count > 1)
        if twice:
            errors.append(f"{source}: {kind} name '{twice[0]}' given twice: names must be unique")
    known, parent = set(links), {}
    for j in robot.joints:
        for end in ("parent", "child"):
            if getattr(j, end) not in known:
                errors.append(f"{source}: joint '{j.name}': its {end} link {_short(getattr(j, end))} is not in "
                              "the URDF: add the link or fix the name")
        if j.child in parent:
            errors.append(f"{source}: link '{j.child}' is the child of two joints, "
                          f"'{parent[j.child]}' and '{j.name}': a link has one parent joint")
        parent.setdefault(j.child, j.name)
    if errors:
        return
    children: dict[str, list] = {}
    for j in robot.joints:
        children.setdefault(j.parent, []).append(j.child)
    reached, todo = set(), [l for l in links if l not in parent]
    while todo:
        link = todo.pop()
        reached.add(link)
        todo.extend(c for c in children.get(link, []) if c not in reached)
    cycle = [l for l in links if l not in reached]
    if cycle:
        errors.append(f"{source}: the joints form a cycle through the links {', '.join(cycle[:8])}: "
                      "a URDF is a tree; remove the joint that closes the loop")


def _check_inertial(link, source: str, errors: list) -> None:
    """An <inertial> as the arm file's link: mass >= 0, inertia symmetric positive semi-definite."""
    inertial = link.inertial
    if inertial is None:
        return
    where = f"link[{link.name}].inertial"
    if inertial.inertia is None:
        errors.append(f"{source}: link '{link.name}': <inertial> has no <inertia ixx=... iyy=... "
                      "izz=... ixy=... ixz=... iyz=.../>: add it (zeros for a point mass); urdfdom reports it as an "
                      "error too")
        return
    if not _finite_transform(inertial.origin):
        errors.append(f"{source}: field '{where}.origin': expected finite xyz and rpy of magnitude <= "
                      f"{MAX_MAGNITUDE:g}")
    inertia = np.asarray(inertial.inertia, dtype=float)
    t = Table({"mass": float(inertial.mass or 0.0), "inertia": inertia.tolist()}, where, source, errors)
    t.number("mass", lo=0.0, unit="kg")
    before = len(errors)
    matrix = t.matrix3("inertia")
    if len(errors) == before:
        _check_inertia(t, matrix)


def _check_geometry(collision, where: str, source: str, errors: list) -> None:
    g = collision.geometry
    if not _finite_transform(collision.origin):
        errors.append(f"{source}: {where} <origin>: expected finite xyz and rpy of magnitude <= {MAX_MAGNITUDE:g}")
    sizes = {"box": (lambda b: b.size, 3), "sphere": (lambda b: [b.radius], 1),
             "cylinder": (lambda b: [b.radius, b.length], 2), "capsule": (lambda b: [b.radius, b.length], 2)}
    for kind, (values, size) in sizes.items():
        shape = getattr(g, kind, None)
        if shape is not None and not _bounded(values(shape), size, MIN_POSITIVE):
            errors.append(f"{source}: {where} <{kind}>: expected {size} size{'s' if size > 1 else ''} in "
                          f"[{MIN_POSITIVE:g}, {MAX_MAGNITUDE:g}] m, got "
                          f"{clip(str(np.asarray(values(shape)).tolist()), 200)}")
            return
    if g.mesh is not None:
        if not g.mesh.filename:
            errors.append(f"{source}: {where} <mesh>: has no filename: give filename=\"package://...\" or a "
                          "primitive shape")
        elif g.mesh.scale is not None and not (_bounded(np.abs(g.mesh.scale), None, MIN_POSITIVE)   # < 0: mirrored
                                                and np.asarray(g.mesh.scale).size in (1, 3)):
            scale = clip(str(np.asarray(g.mesh.scale).tolist()), 200)
            errors.append(f"{source}: {where} <mesh scale>: expected 1 or 3 numbers of magnitude in "
                          f"[{MIN_POSITIVE:g}, {MAX_MAGNITUDE:g}], got {scale}")
    elif all(getattr(g, k, None) is None for k in sizes):
        errors.append(f"{source}: {where}: <geometry> has no shape: give a box, cylinder, sphere or mesh")


def _sidecar(path: Path | None) -> tuple[dict, str, bytes]:
    if path is None:
        return {}, "<no sidecar>", b""
    data, raw = read_toml(path, "hydrodynamics file")
    return data, str(path), raw


def _chain(robot, chain: Table, source: str, locked: set) -> tuple[list, str, str]:
    """The movable joints from base to tip that are not locked, the base link and the tip link.
    Without ``[chain] tip``: the single serial chain's last moving link; a tree is refused."""
    joints = {j.child: j for j in robot.joints}           # each link has at most one parent joint
    children: dict[str, list] = {}
    for j in robot.joints:
        children.setdefault(j.parent, []).append(j)
    links = [l.name for l in robot.links]
    roots = [l for l in links if l not in joints]
    leaves = [l for l in links if l not in children]
    if len(roots) != 1 or not leaves:
        raise ArmFileError(f"{source}: the URDF's links do not form one tree (roots {roots}, leaves {leaves}): "
                           "check the joints' parent and child links")

    def path(base, tip):
        out, link = [], tip
        while link != base:
            if link not in joints:
                return None
            out.append(joints[link])
            link = joints[link].parent
        return out[::-1]

    def movable(p):
        return [j for j in p if j.type in MOVABLE and j.name not in locked]

    errors = len(chain.errors)
    base = chain.string("base", roots[0])
    tip = chain.string("tip", "") if chain.has("tip") else None
    if len(chain.errors) > errors:
        chain.check()
    if base not in links:
        raise chain.fail("base", f"a link of the URDF ({', '.join(links)})", base)
    if tip is not None:
        if tip not in links or path(base, tip) is None:
            raise chain.fail("tip", f"a link below '{base}'", tip)
    else:
        ends = {leaf: tuple(j.name for j in movable(path(base, leaf))) for leaf in leaves
                if path(base, leaf) is not None}
        longest = max(ends.values(), key=len)
        if not longest or any(not set(e) <= set(longest) for e in ends.values()):
            tips = sorted(leaf for leaf, e in ends.items() if e)
            raise ArmFileError(f"{source}: the URDF is a tree: choose the serial chain with [chain] base = "
                               f"\"{base}\", tip = one of {', '.join(tips)}")
        tip = next(j for j in robot.joints if j.name == longest[-1]).child   # the last moving link
    moving = movable(path(base, tip))
    for j in moving:
        if j.mimic is not None:
            raise ArmFileError(f"{source}: joint '{j.name}' of the chain mimics '{j.mimic.joint}': mimic joints "
                               f"cannot be generated; choose a chain without it or lock it ([chain.lock] "
                               f"{j.name} = value)")
    for j in path(base, tip):
        if j.type in ("floating", "planar"):
            raise ArmFileError(f"{source}: joint '{j.name}' is {j.type}: only revolute, continuous, prismatic "
                               "and fixed joints can be in the chain")
    if not moving:
        raise ArmFileError(f"{source}: no movable joint between '{base}' and '{tip}'")
    return moving, base, tip


def _unit_axis(joint, source: str) -> np.ndarray:
    axis = np.array(joint.axis if joint.axis is not None else (1.0, 0.0, 0.0), dtype=float)
    norm = np.linalg.norm(axis)
    if not norm > 1e-12:
        raise ArmFileError(f"{source}: joint '{joint.name}' has a zero axis: give <axis xyz=...> a direction")
    return axis / norm


def load_urdf(path, hydro=None) -> Setup:
    """A URDF arm with its hydrodynamics sidecar (optional: defaults and derived cylinders)."""
    path = Path(path)
    robot = _parse(path).robot
    _check_urdf(robot, str(path))
    data, source, raw = _sidecar(hydro)
    top = Table(data, "", source)
    name = top.string("name", "".join(c if c in IDENTIFIER_CHARS else "_" for c in robot.name.lower()) or "arm")
    if not is_identifier(name):
        if not top.has("name"):
            raise ArmFileError(f"{path}: the robot name {_short(robot.name)} does not make {NAME_RULE}: give "
                               "name = \"...\" in the hydrodynamics sidecar (--hydro)")
        raise top.fail("name", NAME_RULE, name)
    shared = read_shared(top)
    fluid, drive_tab = shared.fluid, shared.drive
    chain_tab = top.table("chain", {})
    locks = chain_tab.table("lock", {})
    lock_values = {k: locks.number(k, unit="rad | m") for k in locks.data}
    try:
        moving, base, tip = _chain(robot, chain_tab, source, set(lock_values))
        if len(moving) > MAX_LINKS:
            raise ArmFileError(f"{source}: {len(moving)} movable joints from '{base}' to '{tip}', more than "
                               f"{MAX_LINKS}: choose a shorter chain or lock joints ([chain] tip, [chain.lock])")
    except ArmFileError as exc:                 # reported with the errors found so far
        top.errors.append(str(exc))
        top.check()
    chain_tab.done()
    top.errors.extend(_check_numbers(robot, str(path), *_used(robot, moving, base), f"'{base}' -> '{tip}'"))
    top.check()                                 # nothing is computed from a chain with bad numbers
    link_tables = top.table("link", {})
    tool_tip, controller, scenario, runtime, controller_runtime, vehicle, log = read_settings_keys(
        top, len(moving), fluid, tuple(j.name for j in moving))
    top.done()
    try:
        reduced = _reduce(robot, moving, base, tip, lock_values, source, _resolver(path))
    except FileNotFoundError as exc:
        raise ArmFileError(f"{path}: {exc}: install the robot's mesh package, or give the cylinders of the links "
                           "in the sidecar ([link.NAME] radius, length, axis)") from None
    except ArmFileError as exc:                   # a mesh refused (geometry, _resolver)
        raise ArmFileError(f"{path}: {exc}") from None
    except OSError as exc:                        # a mesh path the system cannot open (too long, ...)
        raise ArmFileError(f"{path}: a collision mesh {clip(str(exc.filename), 200)}: {exc.strerror}") from None
    _check_link_tables(link_tables, robot, moving, reduced.owner)
    links, derived, limits = [], {}, []
    for i, (joint, body, shapes) in enumerate(reduced):
        t = link_tables.table(joint.child, {})
        cylinder = None
        given = [k for k in ("radius", "length", "axis", "origin") if t.has(k)]
        if not given:
            cylinder = enclosing_cylinder(shapes, body.com)
            derived[joint.child] = cylinder
        else:
            for key in ("radius", "length", "axis"):
                if not t.has(key):
                    t.error(key, "the whole cylinder (radius, length, axis; origin optional) or none of it "
                                 f"(derived from the collision geometry); given only {', '.join(given)}")
                    cylinder = {"radius": 1.0, "length": 1.0, "axis": (0.0, 0.0, 1.0)}   # placeholder
        hydro_ = read_hydro(t, fluid, drive_tab, tuple(body.com), cylinder)
        urdf_limit = _urdf_limit(joint)
        limits.append(read_limit(t.table("limit"), urdf_limit or JointLimit()) if t.has("limit") else urdf_limit)
        t.done()
        placement = reduced.placements[i]
        axis = _unit_axis(joint, source)
        links.append(Link("prismatic" if joint.type == "prismatic" else "revolute", freeze(placement[:3, :3]),
                          tuple(float(x) for x in placement[:3, 3]), tuple(float(x) for x in axis),
                          0.0, body.mass, tuple(float(x) for x in body.com), freeze(body.inertia), **hydro_))
    top.check()
    tool = tuple(float(x) for x in (reduced.tip_transform @ np.array([*tool_tip, 1.0]))[:3])
    digest = hashlib.sha256(path.read_bytes() + raw).hexdigest()
    arm = Arm(name, tuple(links), shared.gravity, shared.slices, tool, fluid, str(path), digest, shared.drag_method,
              runtime)
    setup = Setup(arm, replace(controller, runtime=controller_runtime), scenario, limits=limits_of(limits),
                  vehicle=vehicle, log=log)
    return replace(setup, derived=derived, link_names=tuple(joint.child for joint, _, _ in reduced))


def _urdf_limit(joint) -> JointLimit | None:
    """The joint's <limit> (continuous joints: no position limits; 0 means none in a URDF)."""
    lim = joint.limit
    if lim is None:
        return None

    def given(v, default):
        return default if v is None else float(v)
    bounded = joint.type != "continuous" and not (lim.lower in (None, 0.0) and lim.upper in (None, 0.0))
    return JointLimit(lower=given(lim.lower, -math.inf) if bounded else -math.inf,
                      upper=given(lim.upper, math.inf) if bounded else math.inf,
                      velocity=given(lim.velocity, math.inf) or math.inf,
                      effort=given(lim.effort, math.inf) or math.inf)


class _Reduced(list):
    placements: list
    tip_transform: np.ndarray
    owner: dict                # URDF link -> the chain index it moves with (-1: the base)


def _check_link_tables(tables: Table, robot, moving, owner: dict) -> None:
    """Sidecar link tables name chain links; a merged link's table would be ignored: refuse it."""
    chain_links = [j.child for j in moving]
    for name, value in tables.data.items():
        tables.used.add(name)
        if not isinstance(value, dict):
            tables.error(name, "a table of the link's cylinder, buoyancy, fluid and drive", value)
        elif name in chain_links:
            continue
        elif name in owner:
            carrier = "the base" if owner[name] < 0 else f"chain link '{chain_links[owner[name]]}'"
            tables.error(name, f"a moving link of the chain ({', '.join(chain_links)}); '{name}' is fixed to "
                               f"{carrier}: give its cylinder there")
        else:
            tables.error(name, f"a link of the URDF ({', '.join(l.name for l in robot.links)})", name)


def _reduce(robot, moving, base, tip, lock_values, source, resolve) -> _Reduced:
    """Per chain joint: (joint, merged body in its link frame, collision shapes in that frame);
    plus each joint's placement in the previous chain link's frame and the tip link in the last."""
    by_name = {l.name: l for l in robot.links}
    children: dict[str, list] = {}
    for j in robot.joints:
        children.setdefault(j.parent, []).append(j)
    chain_children = {j.child for j in moving}
    owner_of = {}                                          # link -> (chain index, transform into its frame)
    out, placements = _Reduced(), []

    def visit(link, index, transform):
        owner_of[link] = (index, transform)
        for j in children.get(link, []):
            if j.child in chain_children:
                continue
            if index < 0:                                  # carried by the base: nothing is computed from it
                visit(j.child, index, None)
                continue
            value = lock_values.get(j.name, 0.0) if j.mimic is not None or j.type in MOVABLE else 0.0
            visit(j.child, index, transform @ _transform(j.origin) @ _joint_motion(j, value))

    visit(base, -1, np.eye(4))
    previous = base
    for i, joint in enumerate(moving):
        # the placement: from the previous chain link's frame through fixed/locked joints to the joint
        hops, link = [], joint.parent
        while link != previous:
            parent_joint = next(j for j in robot.joints if j.child == link)
            hops.append(parent_joint)
            link = parent_joint.parent
        placement = np.eye(4)
        for j in reversed(hops):
            value = lock_values.get(j.name, 0.0) if j.type in MOVABLE else 0.0
            placement = placement @ _transform(j.origin) @ _joint_motion(j, value)
        placements.append(placement @ _transform(joint.origin))
        visit(joint.child, i, np.eye(4))
        previous = joint.child
    for name in lock_values:
        if not any(j.name == name for j in robot.joints):
            raise ArmFileError(f"{source}: field 'chain.lock.{name}': no such joint in the URDF")
    bodies = [_Body(0.0, np.zeros(3), np.zeros((3, 3))) for _ in moving]
    shapes = [[] for _ in moving]
    for link_name, (index, transform) in owner_of.items():
        if index < 0:
            continue                                     # carried by the base: does not move
        link = by_name[link_name]
        if link.inertial is not None and link.inertial.mass:
            t = transform @ _transform(link.inertial.origin)
            body = _Body(float(link.inertial.mass), np.zeros(3), np.array(link.inertial.inertia, dtype=float))
            bodies[index] = _merge(bodies[index], body.moved(t))
        for c in link.collisions:
            shapes[index].append(Shape.of(c.geometry, transform @ _transform(c.origin), resolve))
    for joint, body, s in zip(moving, bodies, shapes):
        out.append((joint, body, s))
    out.placements = placements
    out.tip_transform = owner_of[tip][1]
    out.owner = {link: index for link, (index, _) in owner_of.items()}
    return out
