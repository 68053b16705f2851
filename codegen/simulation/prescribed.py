"""The vehicle's response to a recorded arm motion: the joints prescribed from a log, only the vehicle
simulated (``model.passive.response_ode``), written as an IMU and a motion-capture system record it.

Speeds and accelerations of the log come from a Savitzky-Golay filter per joint (a local cubic fitted
over JOINT_FILTER_WINDOW, zero-phase, with the fitted polynomial's exact derivatives; the log resampled
to its median period first), interpolated by cubic splines between samples. RK4 at ``dt`` with the
joints at the stage times; the whole run is one CasADi ``mapaccum`` (no Python loop per step).

Start: at rest at the model's trim attitude for the first posture (``start="trim"``: roll and pitch at
which the moments balance, yaw 0), or at the attitude and body rates recorded at the log's first time
(``start=Recorded(roll, pitch, rates)``, from an IMU): a model whose trim differs from the recorded
attitude then starts out of balance and shows it as a transient.
Outputs per sample: world position (m), attitude (quaternion and roll, pitch, yaw rad), body angular
rate (rad/s, a gyro) and specific force (m/s^2, an accelerometer at the body origin: the true
acceleration minus gravity, body frame). Times are the log's (the vehicle sensors' clock).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.interpolate import CubicSpline
from scipy.optimize import root
from scipy.signal import savgol_filter

from ..description.settings import Setup
from ..model import vehicle as vm
from ..model.passive import attitude_quaternion, response_ode, rk4_step

IMU_COLUMNS = ["t", "x", "y", "z", "qw", "qx", "qy", "qz", "roll", "pitch", "yaw",
               "gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z"]
REPLAY_STEP = 0.01          # s, the replay's RK4 step (halving it moves roll and pitch < 0.01 deg: tests/test_pool.py)
JOINT_FILTER_WINDOW = 0.25  # s, Savitzky-Golay window of the joint log (cubic): ~11 samples of a 45 Hz log
JOINT_FILTER_ORDER = 3

vehicle_ode = response_ode   # the name earlier releases exported here


@dataclass(frozen=True)
class Recorded:
    """A recorded start: roll, pitch (rad) and body rates (rad/s) at the log's first time."""
    roll: float
    pitch: float
    rate: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @staticmethod
    def from_imu(imu, t0: float) -> "Recorded":
        """The IMU's (description.recorded.AttitudeLog) attitude and body rates at ``t0`` (s); up to two of
        its sample periods before its first sample, the first sample's."""
        from ..paths import UsageError
        slack = 2.0 * float(np.median(np.diff(imu.t)))
        if t0 < imu.t[0] - slack or t0 > imu.t[-1]:
            raise UsageError(f"{imu.source}: its times ({imu.t[0]:.3f} s to {imu.t[-1]:.3f} s) do not include the "
                             f"joint log's start {t0:.3f} s: a recorded start needs the IMU there")
        rate = (0.0, 0.0, 0.0) if imu.rate is None else tuple(float(np.interp(t0, imu.t, imu.rate[:, k])) for k in range(3))
        return Recorded(float(np.interp(t0, imu.t, imu.roll)), float(np.interp(t0, imu.t, imu.pitch)), rate)


def smoothed(t_log: np.ndarray, q_log: np.ndarray):
    """t -> (q, qd, qdd) of the log, (n, K) each: Savitzky-Golay on the log resampled at its median
    period, cubic splines between the filtered samples."""
    period = float(np.median(np.diff(t_log)))
    grid = np.arange(t_log[0], t_log[-1] + 0.5 * period, period)
    grid = grid[grid <= t_log[-1] + 1e-12]
    resampled = np.column_stack([np.interp(grid, t_log, q_log[:, j]) for j in range(q_log.shape[1])])
    window = max(int(round(JOINT_FILTER_WINDOW / period)) | 1, JOINT_FILTER_ORDER + 2 | 1)
    window = min(window, len(grid) - (1 - len(grid) % 2))
    if window <= JOINT_FILTER_ORDER:
        splines = [CubicSpline(grid, resampled, axis=0)]
        splines += [splines[0].derivative(1), splines[0].derivative(2)]
    else:
        splines = [CubicSpline(grid, savgol_filter(resampled, window, JOINT_FILTER_ORDER, deriv=d, delta=period, axis=0),
                               axis=0) for d in range(3)]

    def at(t):
        return tuple(np.atleast_2d(s(np.atleast_1d(t))).T for s in splines)
    return at


def trim_attitude(setup: Setup, q0, ode: ca.Function | None = None) -> np.ndarray:
    """The unit quaternion at which the vehicle, at rest with the arm still at ``q0``, has no roll or
    pitch moment (weight, buoyancy and the arm's static reaction balanced; yaw 0): scipy's ``root``."""
    ode = ode or response_ode(setup)
    n, n_f = setup.arm.n, len(setup.vehicle.thrusters)

    def moment(rp):
        s = np.concatenate([np.zeros(3), attitude_quaternion(rp[0], rp[1]), np.zeros(6)])
        return np.array(ode(s, q0, np.zeros(n), np.zeros(n), np.zeros(n_f))[1]).ravel()[3:5]
    sol = root(moment, np.zeros(2), tol=1e-12)
    if not sol.success:
        raise ValueError(f"no trim attitude for the arm at {np.round(q0, 4).tolist()}: {sol.message}")
    return attitude_quaternion(*sol.x)


def quat_of_rpy(roll: float, pitch: float, yaw: float = 0.0) -> np.ndarray:
    """(w, x, y, z) of R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return attitude_quaternion(roll, pitch, yaw)


def respond(setup: Setup, t_log, q_log, dt: float = REPLAY_STEP, thrust=None, trim: bool = True,
            start: Recorded | None = None) -> np.ndarray:
    """The vehicle's response (rows of ``IMU_COLUMNS``, one per ``dt`` from the log's first time) to the
    joint log, from the origin: at rest at the trim attitude of the first posture (``trim``; else level)
    or at the ``start`` recorded; ``thrust`` (N per thruster, default none: passive) held throughout."""
    t_log, q_log = np.asarray(t_log, float), np.asarray(q_log, float)
    n = setup.arm.n
    if q_log.ndim != 2 or q_log.shape[1] != n or len(t_log) != len(q_log):
        raise ValueError(f"a joint log of {n} columns (q_0..q_{n - 1}) and one time per row")
    ode, motion = response_ode(setup), smoothed(t_log, q_log)
    f = np.zeros(len(setup.vehicle.thrusters)) if thrust is None else np.asarray(thrust, float)
    step = rk4_step(_rate(ode, n, f), dt, 3 * n)
    times = np.arange(t_log[0], t_log[-1] + 0.5 * dt, dt)
    times = times[times <= t_log[-1] + 1e-9]
    inputs = np.vstack([np.vstack(motion(times + c)) for c in (0.0, 0.5 * dt, dt)])
    s0 = np.concatenate([np.zeros(3), _start_quaternion(setup, ode, motion(t_log[0])[0][:, 0], trim, start),
                         np.zeros(3), np.array(start.rate if start else (0.0, 0.0, 0.0))])
    nxt, nud = step.mapaccum(len(times))(s0, inputs)
    states = np.hstack([s0[:, None], np.array(nxt)[:, :-1]])
    return np.array([_imu_row(t, s, d) for t, s, d in zip(times, states.T, np.array(nud).T)])


def _rate(ode: ca.Function, n: int, f) -> ca.Function:
    """(s, u = (q, qd, qdd)) -> (s', nu') with the thrusts ``f`` held."""
    s, u = ca.SX.sym("s", 13), ca.SX.sym("u", 3 * n)
    return ca.Function("rate", [s, u], ode(s, u[:n], u[n:2 * n], u[2 * n:], ca.DM(f)))


def _start_quaternion(setup, ode, q0, trim: bool, start: Recorded | None) -> np.ndarray:
    if start is not None:
        return attitude_quaternion(start.roll, start.pitch)
    return trim_attitude(setup, q0, ode) if trim else np.array([1.0, 0.0, 0.0, 0.0])


def _imu_row(t, s, nud) -> np.ndarray:
    quat, nu = s[3:7], s[7:]
    rot = vm.quat_rotation(quat)
    acc = nud[:3] + np.cross(nu[3:], nu[:3]) - rot.T @ np.array([0.0, 0.0, -vm.G])
    return np.concatenate([[t], s[:3], quat, vm.rpy_of(quat), nu[3:], acc])
