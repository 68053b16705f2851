"""The optional ``[vehicle]`` section: the hovering vehicle the arm is mounted on (hang mode).

Body frame b: origin at the vehicle's reference point, x forward, y starboard, z down is the usual
marine choice but any right-handed frame works; everything below is in it. The world frame has
gravity along its -z (the arm file's ``gravity`` is in the arm's frame 0; the vehicle uses
``G = 9.81 m/s^2`` along world -z). Units SI: kg, kg m^2, m, N, N m, s.

Absent section: the arm sits on a fixed base, as it always did (nothing else changes).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .model import Mat3, Vec3, freeze, rotation_about
from .schema import MAGNITUDE, Table, _is_num, _Missing

MAX_THRUSTERS = 16
GRAVITY = 9.81          # m/s^2, world gravity magnitude (world z up): buoyancy = rho GRAVITY volume
Vec6 = tuple[float, float, float, float, float, float]


@dataclass(frozen=True)
class Thruster:
    position: Vec3            # m, body frame
    direction: Vec3           # unit, body frame: the force of a positive command
    f_min: float              # N, most negative thrust (<= 0)
    f_max: float              # N, largest thrust (>= 0)


@dataclass(frozen=True)
class Body:
    """A body fixed to the vehicle (foam, ballast, a DVL, the arm's base module): a point mass at its
    centre of mass and a displaced volume at its centre of buoyancy, body frame."""
    name: str
    mass: float               # kg (in air)
    volume: float             # m^3, displaced
    com: Vec3                 # m, centre of mass
    cob: Vec3                 # m, centre of buoyancy
    buoyancy: float           # N, rho g volume with the file's water density


@dataclass(frozen=True)
class StationKeeping:
    """Pose PID in the body frame, per axis (x, y, z, roll, pitch, yaw)."""
    k_p: Vec6                 # N/m (first three), N m/rad (last three)
    k_i: Vec6                 # N/(m s), N m/(rad s)
    k_d: Vec6                 # N s/m, N m s/rad


@dataclass(frozen=True)
class Vehicle:
    mass: float               # kg, rigid body (dry)
    inertia: Mat3             # kg m^2, about the centre of gravity, body frame
    cg: Vec3                  # m, centre of gravity, body frame
    cb: Vec3                  # m, centre of buoyancy, body frame
    buoyancy: float           # N, rho g V of the vehicle's displaced volume (arm's volume not included)
    added_mass: tuple         # 6x6 kg, kg m, kg m^2 about the body origin (symmetric, PSD)
    linear_damping: Vec6      # N s/m, N m s/rad: diagonal D_l
    quadratic_damping: Vec6   # N s^2/m^2, N m s^2/rad^2: diagonal D_q (D = D_l + D_q |nu|)
    mount_position: Vec3      # m, origin of the arm's frame 0 in the body frame
    mount_rotation: Mat3      # -, frame 0's axes in the body frame (columns)
    thrusters: tuple[Thruster, ...]
    station_keeping: StationKeeping
    bodies: tuple[Body, ...] = ()   # [[vehicle.body]]: fixed to the vehicle, in M_RB and the restoring wrench

    def rigid_mass_matrix(self) -> np.ndarray:
        """M_RB (6x6) about the body origin: the vehicle's mass, CG and inertia about the CG, plus each
        fixed body as a point mass at its centre of mass."""
        def block(m, rg, ic):
            s = skew(rg)
            return np.block([[m * np.eye(3), -m * s], [m * s, ic - m * s @ s]])
        total = block(self.mass, np.array(self.cg), np.array(self.inertia))
        for b in self.bodies:
            total = total + block(b.mass, np.array(b.com), np.zeros((3, 3)))
        return total

    def dry_mass(self) -> float:
        """kg: the vehicle and its fixed bodies (the arm's links not included)."""
        return self.mass + sum(b.mass for b in self.bodies)

    def total_buoyancy(self) -> float:
        """N: the vehicle's and its fixed bodies' buoyancy (the arm's links not included)."""
        return self.buoyancy + sum(b.buoyancy for b in self.bodies)

    def configuration(self) -> np.ndarray:
        """Thruster configuration matrix T (6 x n_thrusters): body wrench = T f."""
        cols = [np.concatenate([t.direction, np.cross(t.position, t.direction)]) for t in self.thrusters]
        return np.array(cols).T


def skew(v) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def read_vehicle(t: Table, density: float) -> Vehicle:
    """The ``[vehicle]`` table; ``density`` (kg/m^3) turns a ``volume`` into buoyancy."""
    mass = t.number("mass", lo=0.0, lo_open=True, unit="kg")
    inertia = t.matrix3("inertia")
    _psd(t, "inertia", np.array(inertia), positive=True)
    cg = t.vector("cg", (0.0, 0.0, 0.0))
    cb = t.vector("cb", (0.0, 0.0, 0.0))
    if t.has("buoyancy") and t.has("volume"):
        t.error("volume", "either buoyancy (N) or volume (m^3), not both: remove one")
    if t.has("volume"):
        buoyancy = density * GRAVITY * t.number("volume", lo=0.0, unit="m^3")
    else:
        buoyancy = t.number("buoyancy", lo=0.0, unit="N")
    added = _matrix6(t, "added_mass")
    _psd(t, "added_mass", np.array(added))
    lin = _vector6(t, "linear_damping", nonnegative=True)
    quad = _vector6(t, "quadratic_damping", nonnegative=True)
    mount_pos = t.vector("mount_position", (0.0, 0.0, 0.0))
    rpy = t.vector("mount_rpy", (0.0, 0.0, 0.0))
    bodies = tuple(_body(row, density) for row in t.tables("body")) if t.has("body") else ()
    _unique_names(t, bodies)
    thrusters = tuple(_thruster(row) for row in t.tables("thruster"))
    if len(thrusters) > MAX_THRUSTERS:
        t.error("thruster", f"at most {MAX_THRUSTERS} [[vehicle.thruster]] tables", f"{len(thrusters)} tables")
    sk = _station_keeping(t.table("station_keeping", {}))
    t.done()
    v = Vehicle(mass, inertia, cg, cb, buoyancy, added, lin, quad, mount_pos, freeze(rpy_matrix(rpy)),
                thrusters, sk, bodies)
    if not t.errors and np.linalg.matrix_rank(v.configuration(), tol=1e-9) < 6:
        t.error("thruster", "thrusters whose configuration matrix has rank 6 (every body force and moment "
                            "reachable): add or turn thrusters",
                f"rank {np.linalg.matrix_rank(v.configuration(), tol=1e-9)}")
    return v


def rpy_matrix(rpy) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll), rad."""
    r, p, y = rpy
    return rotation_about((0, 0, 1), y) @ rotation_about((0, 1, 0), p) @ rotation_about((1, 0, 0), r)


def _thruster(t: Table) -> Thruster:
    pos = t.vector("position")
    d = np.array(t.vector("direction"))
    if np.linalg.norm(d) < 1e-9:
        d = t.error("direction", "a non-zero direction", list(d), np.array([1.0, 0.0, 0.0]))
    f_max = t.number("f_max", lo=0.0, lo_open=True, unit="N")
    f_min = t.number("f_min", -f_max, hi=0.0, unit="N")
    t.done()
    return Thruster(pos, tuple(float(x) for x in d / np.linalg.norm(d)), f_min, f_max)


BODY_NAME_MAX = 64      # characters of a [[vehicle.body]] name (it appears in messages and reports)


def _body(t: Table, density: float) -> Body:
    """One [[vehicle.body]]: name, mass (kg), volume (m^3), com, cob (m; default com)."""
    name = t.string("name")
    if not (0 < len(name) <= BODY_NAME_MAX and name.isprintable()):
        name = t.error("name", f"a printable name of 1 to {BODY_NAME_MAX} characters", name, "body")
    mass = t.number("mass", 0.0, lo=0.0, unit="kg")
    volume = t.number("volume", 0.0, lo=0.0, unit="m^3")
    com = t.vector("com")
    cob = t.vector("cob", com)
    t.done()
    if mass == 0.0 and volume == 0.0:
        t.error("mass", "a mass or a volume > 0 (a body of neither changes nothing): give one, or remove the body",
                mass)
    if volume > 0.0 and density == 0.0:
        t.error("volume", "0 when fluid.medium = \"none\" (no water to displace): remove it", volume)
    return Body(name, mass, volume, com, cob, density * GRAVITY * volume)


def _unique_names(t: Table, bodies) -> None:
    seen = set()
    for k, b in enumerate(bodies):
        if b.name in seen:
            t.error(f"body[{k}].name", "a name no other [[vehicle.body]] has", b.name)
        seen.add(b.name)


def _station_keeping(t: Table) -> StationKeeping:
    sk = StationKeeping(*(_vector6(t, k, nonnegative=True, default=d) for k, d in
                          (("k_p", (200.0,) * 3 + (50.0,) * 3), ("k_i", (10.0,) * 3 + (2.0,) * 3),
                           ("k_d", (100.0,) * 3 + (20.0,) * 3))))
    t.done()
    return sk


def _vector6(t: Table, key: str, nonnegative=False, default=None):
    value = t.raw(key, default) if default is not None else _required(t, key)
    if value is None:
        return (0.0,) * 6
    ok = isinstance(value, (list, tuple)) and len(value) == 6 and all(_is_num(x) for x in value)
    if not ok or (nonnegative and min(value) < 0):
        sign = ", each >= 0" if nonnegative else ""
        return t.error(key, f"a list of 6 numbers (x, y, z, roll, pitch, yaw{sign}; {MAGNITUDE})", value, (0.0,) * 6)
    return tuple(float(x) for x in value)


def _required(t: Table, key: str):
    """The raw value, or None with the reader's own "missing field" error recorded."""
    try:
        return t.raw(key)
    except _Missing:
        return None


def _matrix6(t: Table, key: str):
    """A 6x6 matrix as a 6-list (diagonal) or 6x6 nested list."""
    value = _required(t, key)
    if value is None:
        return freeze6(np.zeros((6, 6)))
    if isinstance(value, (list, tuple)) and len(value) == 6 and all(_is_num(x) for x in value):
        return freeze6(np.diag([float(x) for x in value]))
    if (isinstance(value, (list, tuple)) and len(value) == 6
            and all(isinstance(r, (list, tuple)) and len(r) == 6 and all(_is_num(x) for x in r) for r in value)):
        return freeze6(np.array(value, dtype=float))
    return t.error(key, f"a list of 6 numbers (diagonal) or a 6x6 nested list ({MAGNITUDE})", value,
                   freeze6(np.zeros((6, 6))))


def freeze6(m) -> tuple:
    return tuple(tuple(float(x) for x in row) for row in np.asarray(m))


def _psd(t: Table, key: str, m: np.ndarray, positive=False) -> None:
    scale = max(1.0, float(np.abs(m).max()))
    if not np.allclose(m, m.T, rtol=0, atol=1e-12 * scale):
        t.error(key, "a symmetric matrix", m.tolist())
    elif np.linalg.eigvalsh(m).min() < (1e-12 * scale if positive else -1e-12 * scale):
        t.error(key, "a positive " + ("definite" if positive else "semi-definite") + " matrix", m.tolist())

