"""Recorded trials of a rig, prepared once for fitting and scoring: the joint log through the arm file's
``[log]`` map, the IMU and motion-capture attitude, the segments where motion capture lost track, and
the score the pool benchmark and the independent check use.

Score of a replay (per trial): roll and pitch minus their mean over the SCORE_PRE seconds before
``start_time``, predicted and measured alike; the RMS of their difference from ``start_time`` to the end
of the log, in degrees, against motion capture where it tracks (and against the IMU's attitude).

Motion capture loses track where the IMU does not (jumps of tens of degrees, gaps in time): a sample is
left out where its roll or pitch differs from the IMU's, less their median difference over the trial,
by more than MOCAP_FAULT, or where it borders a gap longer than MOCAP_GAP; the share left out is
reported. Smaller steps (a degree or two when a marker is swapped) stay in: where the IMU and motion
capture disagree by that much, neither is known to be right, and the score keeps what was recorded.
Without an IMU only the gaps are detected.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..description.recorded import AttitudeLog, JointLog, Trial, read_attitude, read_joint_log
from ..description.settings import Setup
from ..paths import UsageError

SCORE_PRE = 0.5            # s, the window before start_time whose mean is each signal's zero
MOCAP_FAULT = np.radians(3.0)    # rad, a sample against the IMU (less their median difference): lost track
MOCAP_GAP = 0.25           # s, a gap in the motion capture's times longer than this: lost track around it
MIN_AFTER_START = 1.0      # s of log a trial needs after its start_time


@dataclass(frozen=True)
class TrialData:
    name: str
    joints: JointLog               # times on the sensors' clock (the [log] time_offset applied)
    imu: AttitudeLog | None
    mocap: AttitudeLog | None
    start_time: float | None       # s; None: a baseline (the arm still)
    mocap_valid: np.ndarray | None  # bool per motion-capture sample

    @property
    def reference(self) -> AttitudeLog | None:
        """What a replay is scored against: motion capture, else the IMU."""
        return self.mocap if self.mocap is not None else self.imu


def load_trial(setup: Setup, trial: Trial) -> TrialData:
    """Read one trial's files through ``setup.log`` (UsageError naming the file and column)."""
    log = setup.log
    if log is None:
        raise UsageError(f"{setup.arm.source}: no [log] table: add one that maps the recorded files' columns "
                         "(docs/hang-mode.md, 'Recorded trials')")
    joints = read_joint_log(trial.joint_states, setup.arm.n, log)
    imu = _attitude(trial.imu, log.imu, "imu", setup) if trial.imu else None
    mocap = _attitude(trial.mocap, log.mocap, "mocap", setup) if trial.mocap else None
    if trial.start_time is not None:
        lo, hi = trial.start_time - SCORE_PRE, trial.start_time + MIN_AFTER_START
        if lo < joints.t[0] or hi > joints.t[-1]:
            raise UsageError(f"{trial.joint_states}: the log runs from {joints.t[0]:.3f} s to {joints.t[-1]:.3f} s, "
                             f"shorter than trial '{trial.name}' needs ({lo:.3f} s to {hi:.3f} s: {SCORE_PRE:g} s before "
                             f"start_time {trial.start_time:g} s, {MIN_AFTER_START:g} s after)")
    for sensor in (imu, mocap):
        if sensor is not None and (sensor.t[-1] < joints.t[0] or sensor.t[0] > joints.t[-1]):
            raise UsageError(f"{sensor.source}: its times ({sensor.t[0]:.3f} s to {sensor.t[-1]:.3f} s) do not overlap "
                             f"the joint log's ({joints.t[0]:.3f} s to {joints.t[-1]:.3f} s): check log.time_offset")
    valid = mocap_valid(mocap, imu) if mocap is not None else None
    return TrialData(trial.name, joints, imu, mocap, trial.start_time, valid)


def _attitude(path, columns, what: str, setup: Setup) -> AttitudeLog:
    if columns is None:
        raise UsageError(f"{path}: the trial gives an {what} file but {setup.arm.source} has no [log.{what}] table "
                         "mapping its columns: add one")
    return read_attitude(path, columns, what)


def mocap_valid(mocap: AttitudeLog, imu: AttitudeLog | None) -> np.ndarray:
    """Per motion-capture sample: True where it tracks (module docstring)."""
    valid = np.ones(len(mocap.t), bool)
    gap = np.diff(mocap.t) > MOCAP_GAP
    valid[:-1] &= ~gap
    valid[1:] &= ~gap
    if imu is None:
        return valid
    inside = (mocap.t >= imu.t[0]) & (mocap.t <= imu.t[-1])
    if not inside.any():
        return valid
    for name in ("roll", "pitch"):
        diff = getattr(mocap, name) - np.interp(mocap.t, imu.t, getattr(imu, name))
        valid &= ~inside | (np.abs(diff - np.median(diff[inside])) <= MOCAP_FAULT)
    return valid


def score(t, roll, pitch, sensor: AttitudeLog, start_time: float, valid=None) -> dict:
    """The benchmark's score of a replay (t, roll, pitch: rad) against ``sensor`` (module docstring):
    RMS in degrees of roll and pitch changes, the "vehicle does not move" RMS, the share left out."""
    keep = np.ones(len(sensor.t), bool) if valid is None else valid
    pre = keep & (sensor.t >= start_time - SCORE_PRE) & (sensor.t < start_time)
    window = keep & (sensor.t >= start_time) & (sensor.t <= t[-1])
    pre_model = (t >= start_time - SCORE_PRE) & (t < start_time)
    if not pre.any() or not window.any() or not pre_model.any():
        raise UsageError(f"{sensor.source}: no valid sample {'before' if not pre.any() else 'after'} start_time "
                         f"{start_time:g} s to score against")
    out = {}
    for name, predicted in (("roll", roll), ("pitch", pitch)):
        measured = getattr(sensor, name)
        m = measured[window] - measured[pre].mean()
        p = np.interp(sensor.t[window], t, predicted) - predicted[pre_model].mean()
        out[f"{name}_rms_deg"] = float(np.degrees(np.sqrt(np.mean((p - m) ** 2))))
        out[f"{name}_still_rms_deg"] = float(np.degrees(np.sqrt(np.mean(m ** 2))))
        spread = float(np.std(p) * np.std(m))
        out[f"{name}_correlation"] = float(np.mean((p - p.mean()) * (m - m.mean())) / spread) if spread > 0 else float("nan")
    in_time = (sensor.t >= start_time) & (sensor.t <= t[-1])
    out["left_out_share"] = float(1.0 - window.sum() / max(1, in_time.sum()))
    return out


def replay_scores(setup: Setup, tr: TrialData, start: str = "trim") -> tuple[dict, dict]:
    """Replay a trial with the full model (``simulation.prescribed.respond``; ``start``: "trim" or
    "recorded" from its IMU) and score it against motion capture and the IMU: ({sensor: score},
    curves for the plot)."""
    from ..simulation.prescribed import Recorded, respond
    begin = Recorded.from_imu(tr.imu, tr.joints.t[0]) if start == "recorded" else None
    rows = respond(setup, tr.joints.t, tr.joints.q, start=begin)
    t, roll, pitch = rows[:, 0], rows[:, 8], rows[:, 9]
    scores, curves = {}, {"start_time": tr.start_time}
    pre = (t >= tr.start_time - SCORE_PRE) & (t < tr.start_time)
    curves["predicted"] = (t, np.column_stack([roll - roll[pre].mean(), pitch - pitch[pre].mean()]))
    for key, sensor, valid in (("mocap", tr.mocap, tr.mocap_valid), ("imu", tr.imu, None)):
        if sensor is None:
            continue
        scores[key] = score(t, roll, pitch, sensor, tr.start_time, valid)
        keep = np.ones(len(sensor.t), bool) if valid is None else valid
        p = keep & (sensor.t >= tr.start_time - SCORE_PRE) & (sensor.t < tr.start_time)
        curves[key] = (sensor.t[keep], np.column_stack([sensor.roll[keep] - sensor.roll[p].mean(),
                                                        sensor.pitch[keep] - sensor.pitch[p].mean()]))
    if tr.mocap is not None:
        scores["mocap_all_samples"] = score(t, roll, pitch, tr.mocap, tr.start_time)
    return scores, curves
