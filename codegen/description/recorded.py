"""Recorded trials as they come: the ``[log]`` table of an arm file or sidecar maps a recorded file's
named columns onto the model, and the readers turn such files into named arrays once, here at the
boundary; nothing downstream knows a column name.

    [log]
    time = "time_secs"            # the joint-states file's time column, s
    time_offset = 0.0             # s, added to the joint-states times: the vehicle sensors' clock
    [[log.joint]]                 # one per joint of the chain, in chain order
    name = "axis_e"               # optional: the chain joint's name (URDF), checked
    column = "axis_e_pos"         # rad | m
    offset = 3.07                 # the recorded value at the model's zero; q = sign (column - offset)
    sign = 1                      # +1 or -1
    [log.imu]                     # optional: an IMU's file (identify-rig, run --imu)
    time = "time_secs"
    quaternion = ["w_ori", "x_ori", "y_ori", "z_ori"]   # w, x, y, z: body to world, world z up
    rate = ["x_angvel", "y_angvel", "z_angvel"]           # optional: body rates, rad/s
    [log.mocap]                   # optional: motion capture
    time = "time_secs"
    roll = "roll"                 # rad; or quaternion = [...]
    pitch = "pitch"
    z = "z_pose"                  # optional: vertical position, m (world z up)

Without a ``[log]`` table a joint log is the project's own CSV: header ``t,q0,...,q{n-1}``.
Files may be gzip-compressed (``.gz``). Every problem is a ``UsageError`` naming the file, the column
(and the ``[log]`` field that asked for it) and the fix: a missing column, a joint without a column,
times that do not increase, a log shorter than what it is used for.
"""
from __future__ import annotations

import csv
import gzip
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..paths import UsageError
from .schema import Table

MIN_ROWS = 5            # samples of a log, at least
MAX_COLUMN_NAME = 128   # characters of a column name in the [log] table


@dataclass(frozen=True)
class JointColumn:
    column: str             # the recorded file's column
    offset: float           # rad | m: its value at the model's zero
    sign: float             # +1 or -1
    name: str = ""          # the chain joint's name it was checked against ("" : not given)


@dataclass(frozen=True)
class AttitudeColumns:
    """An attitude sensor's columns: a quaternion (w, x, y, z) or roll and pitch (rad); rates optional."""
    time: str
    quaternion: tuple[str, ...] = ()
    roll: str = ""
    pitch: str = ""
    rate: tuple[str, ...] = ()
    z: str = ""             # optional: the vertical position (m, world z up; motion capture)


@dataclass(frozen=True)
class LogMap:
    time: str
    time_offset: float      # s: sensor time = joint-states time + time_offset
    joints: tuple[JointColumn, ...]
    imu: AttitudeColumns | None = None
    mocap: AttitudeColumns | None = None


@dataclass(frozen=True)
class JointLog:
    """(K,) times on the vehicle sensors' clock (s) and (K, n) joint positions in the model's zero (rad | m)."""
    t: np.ndarray
    q: np.ndarray
    source: str


@dataclass(frozen=True)
class AttitudeLog:
    """(K,) times (s), roll and pitch (rad, Z-Y-X: world z up), body rates (K, 3) rad/s or None, the
    vertical position (K,) m or None."""
    t: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray
    rate: np.ndarray | None
    source: str
    z: np.ndarray | None = None


# -- the [log] table -------------------------------------------------------------------------

def _column(t: Table, key: str, default=None) -> str:
    value = t.string(key) if default is None else t.string(key, default)
    if not (0 < len(value) <= MAX_COLUMN_NAME) or "," in value or not value.isprintable():
        return t.error(key, f"a column name of 1 to {MAX_COLUMN_NAME} printable characters without a comma", value,
                       "t")
    return value


def _columns(t: Table, key: str, size: int, meaning: str) -> tuple[str, ...]:
    value = t.raw(key)
    if not (isinstance(value, list) and len(value) == size and all(isinstance(v, str) and 0 < len(v) <= MAX_COLUMN_NAME
                                                                   for v in value)):
        return tuple(t.error(key, f"a list of {size} column names ({meaning})", value, ("x",) * size))
    return tuple(value)


def _attitude(t: Table) -> AttitudeColumns:
    time = _column(t, "time")
    quat = _columns(t, "quaternion", 4, "w, x, y, z") if t.has("quaternion") else ()
    roll = _column(t, "roll") if t.has("roll") else ""
    pitch = _column(t, "pitch") if t.has("pitch") else ""
    rate = _columns(t, "rate", 3, "body x, y, z rates, rad/s") if t.has("rate") else ()
    z = _column(t, "z") if t.has("z") else ""
    t.done()
    if bool(quat) == bool(roll or pitch) or (not quat and not (roll and pitch)):
        t.error("quaternion", "either quaternion = [w, x, y, z columns] or both roll and pitch columns")
    return AttitudeColumns(time, quat, roll, pitch, rate, z)


def read_log_map(t: Table, joint_names: tuple[str, ...]) -> LogMap:
    """The ``[log]`` table for a chain of ``len(joint_names)`` joints (names "" where the file has none)."""
    time = _column(t, "time")
    offset = t.number("time_offset", 0.0, unit="s")
    rows = t.tables("joint")
    joints = []
    for k, row in enumerate(rows):
        name = row.string("name", "")
        column = _column(row, "column")
        zero = row.number("offset", 0.0, unit="rad | m")
        sign = row.number("sign", 1.0)
        row.done()
        if sign not in (1.0, -1.0):
            row.error("sign", "1 or -1 (the recorded joint turns with the model's, or against it)", sign)
        if name and k < len(joint_names) and joint_names[k] and name != joint_names[k]:
            row.error("name", f"the name of chain joint {k}, '{joint_names[k]}' (the [[log.joint]] tables follow "
                              "the chain from base to tip)", name)
        joints.append(JointColumn(column, zero, sign, name))
    if len(rows) != len(joint_names):
        missing = ", ".join(n or f"joint {k}" for k, n in enumerate(joint_names[len(rows):], len(rows)))
        t.error("joint", f"one [[log.joint]] table per joint of the chain ({len(joint_names)}, base to tip)"
                + (f": {missing} has no column" if len(rows) < len(joint_names) else ""), f"{len(rows)} tables")
    imu = _attitude(t.table("imu")) if t.has("imu") else None
    mocap = _attitude(t.table("mocap")) if t.has("mocap") else None
    t.done()
    return LogMap(time, offset, tuple(joints), imu, mocap)


# -- the files -------------------------------------------------------------------------------

def _open(path: Path):
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise UsageError(f"{path}: no such file: check the path") from None
    except OSError as exc:
        raise UsageError(f"{path}: cannot read it: {exc.strerror}") from None
    if path.suffix == ".gz":
        try:
            raw = gzip.decompress(raw)
        except (OSError, EOFError) as exc:
            raise UsageError(f"{path}: not a readable gzip file: {exc}") from None
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        raise UsageError(f"{path}: not a text CSV file (UTF-8)") from None


def read_table(path, wanted: dict[str, str], what: str) -> dict[str, np.ndarray]:
    """The columns ``wanted`` ({column: the field that asks for it}) of a CSV with one header line, as
    float arrays; every value finite."""
    path = Path(path)
    text = _open(path)
    reader = csv.reader(io.StringIO(text))
    header = [h.strip() for h in next(reader, [])]
    missing = [(c, f) for c, f in wanted.items() if c not in header]
    if missing:
        c, f = missing[0]
        have = ", ".join(header)[:300] or "none"
        raise UsageError(f"{path}: no column '{c}' ({f}) in this {what}; its columns: {have}")
    index = {c: header.index(c) for c in wanted}
    rows = [r for r in reader if r and any(x.strip() for x in r)]
    if len(rows) < MIN_ROWS:
        raise UsageError(f"{path}: {len(rows)} rows; a {what} needs at least {MIN_ROWS}")
    out = {}
    for c, k in index.items():
        try:
            values = np.array([float(r[k]) for r in rows])
        except (ValueError, IndexError):
            bad = next(i for i, r in enumerate(rows) if not _number(r, k))
            raise UsageError(f"{path}: row {bad + 2}, column '{c}': {rows[bad][k] if k < len(rows[bad]) else 'missing'!r}"
                             " is not a number") from None
        if not np.all(np.isfinite(values)):
            bad = int(np.argmax(~np.isfinite(values)))
            raise UsageError(f"{path}: row {bad + 2}, column '{c}': {values[bad]} is not a finite number")
        out[c] = values
    return out


def _number(row, k) -> bool:
    try:
        float(row[k])
        return True
    except (ValueError, IndexError):
        return False


def _increasing(path, t: np.ndarray, column: str) -> None:
    dt = np.diff(t)
    if not np.all(dt > 0):
        k = int(np.argmax(dt <= 0))
        how = "repeats" if dt[k] == 0 else "goes backwards"
        raise UsageError(f"{path}: column '{column}': time {how} at row {k + 3} ({t[k]:.9g} s, then {t[k + 1]:.9g} s): "
                         "drop the repeated samples or sort the rows")


def read_joint_log(path, n: int, log: LogMap | None) -> JointLog:
    """A joint-states file through the ``[log]`` map (or the plain ``t,q0,...`` CSV without one)."""
    path = Path(path)
    if log is None:
        names = ["t"] + [f"q{i}" for i in range(n)]
        cols = read_table(path, {c: "the joint log's header t,q0,...,q{n-1} (no [log] table in the arm file)"
                                 for c in names}, "joint log")
        t, q = cols["t"], np.column_stack([cols[f"q{i}"] for i in range(n)])
        column, offset = "t", 0.0
    else:
        wanted = {log.time: "log.time"} | {j.column: f"log.joint[{k}].column" for k, j in enumerate(log.joints)}
        cols = read_table(path, wanted, "joint-states file")
        t = cols[log.time]
        q = np.column_stack([j.sign * (cols[j.column] - j.offset) for j in log.joints])
        column, offset = log.time, log.time_offset
    _increasing(path, t, column)
    return JointLog(t + offset, q, str(path))


def read_attitude(path, columns: AttitudeColumns, what: str) -> AttitudeLog:
    """An IMU or motion-capture file (``what``: "imu" | "mocap", the [log] table it is mapped by)."""
    path = Path(path)
    field = f"log.{what}"
    wanted = {columns.time: f"{field}.time"}
    for key in ("quaternion", "rate"):
        wanted |= {c: f"{field}.{key}" for c in getattr(columns, key)}
    if columns.roll:
        wanted |= {columns.roll: f"{field}.roll", columns.pitch: f"{field}.pitch"}
    if columns.z:
        wanted |= {columns.z: f"{field}.z"}
    cols = read_table(path, wanted, f"{what} file")
    t = cols[columns.time]
    _increasing(path, t, columns.time)
    if columns.quaternion:
        w, x, y, z = (cols[c] for c in columns.quaternion)
        norm = np.sqrt(w * w + x * x + y * y + z * z)
        if np.any(norm < 0.5):
            bad = int(np.argmax(norm < 0.5))
            raise UsageError(f"{path}: row {bad + 2}: the quaternion ({field}.quaternion) has norm {norm[bad]:.3g}, "
                             "not a unit quaternion: check the column order (w, x, y, z)")
        w, x, y, z = w / norm, x / norm, y / norm, z / norm
        roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
        pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    else:
        roll, pitch = cols[columns.roll], cols[columns.pitch]
    rate = np.column_stack([cols[c] for c in columns.rate]) if columns.rate else None
    return AttitudeLog(t, roll, pitch, rate, str(path), cols[columns.z] if columns.z else None)


# -- a set of trials (identify-rig, the pool benchmark) -----------------------------------------

@dataclass(frozen=True)
class Trial:
    name: str
    joint_states: Path
    imu: Path | None
    mocap: Path | None
    start_time: float | None    # s, when the arm starts moving (None: the arm stays still: a baseline)


def read_trials(path) -> tuple[Trial, ...]:
    """A trials file: ``[[trial]]`` tables of name, joint_states, imu, mocap (paths relative to the file)
    and start_time (s; absent for a baseline with the arm still)."""
    from .schema import read_toml
    path = Path(path)
    data, _ = read_toml(path, "trials file", UsageError)
    top = Table(data, "", str(path))
    trials, names = [], set()
    for row in top.tables("trial"):
        name = row.string("name")
        files = {k: row.string(k) if k == "joint_states" or row.has(k) else None for k in ("joint_states", "imu", "mocap")}
        start = row.number("start_time", unit="s") if row.has("start_time") else None
        row.done()
        if name in names:
            row.error("name", "a name no other [[trial]] has", name)
        names.add(name)
        paths = {k: (path.parent / v) if v else None for k, v in files.items()}
        for k, p in paths.items():
            if p is not None and not p.is_file():
                row.error(k, "an existing file (relative to the trials file)", str(p))
        trials.append(Trial(name, paths["joint_states"], paths["imu"], paths["mocap"], start))
    top.done()
    try:
        top.check()
    except Exception as exc:
        raise UsageError(str(exc)) from None
    return tuple(trials)
