"""The model against the Hinsdale pool trials (docs/hang-mode.md "The pool"): leave one trial out over the
development trials (fit the rig on the others with identify-rig's fit, replay the one left out with the full
model from its recorded joint log), scored as the independent check scores (identification.rig_data.score)
against motion capture and against the IMU; beside it the vehicle that does not move, the experimenters'
hand calibration, the shipped BlueROV2 example (examples/vehicles/) and the shipped fitted rig
(examples/pool/hinsdale.hydro.toml, fitted on every development trial: in-sample). Also the spread of the
parameters over the leave-one-out fits (a jackknife over trials) and the cost of a fit and of a replay.

    PYTHONPATH=$PWD python3 bench/pool.py [--out docs/figures/pool.json] [--only NAME ...]
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

from codegen.description.load import load_setup
from codegen.description.recorded import read_trials
from codegen.identification.rig import fit_rig
from codegen.identification.rig_data import load_trial, replay_scores

POOL = Path("examples/pool")
URDF, HAND, FITTED, TRIALS = POOL / "hinsdale.urdf", POOL / "hinsdale_hand.hydro.toml", POOL / "hinsdale.hydro.toml", POOL / "trials.toml"
BLUEROV = (Path("examples/vehicles/alpha5.urdf"), Path("examples/vehicles/alpha5_bluerov2.hydro.toml"))
# The pool files' columns for the BlueROV2 example's arm (Reach's description: its joint zero is the encoders')
BLUEROV_LOG = """
[log]
time = "time_secs"
[[log.joint]]
column = "axis_e_pos"
[[log.joint]]
column = "axis_d_pos"
[[log.joint]]
column = "axis_c_pos"
[[log.joint]]
column = "axis_b_pos"
[[log.joint]]
column = "axis_a_pos"
[log.imu]
time = "time_secs"
quaternion = ["w_ori", "x_ori", "y_ori", "z_ori"]
rate = ["x_angvel", "y_angvel", "z_angvel"]
[log.mocap]
time = "time_secs"
roll = "roll"
pitch = "pitch"
z = "z_pose"
"""
PARTS = ("loo", "hand", "fitted", "bluerov", "mixed", "baselines", "cost")
# The experimenters' own simulation, scored the same way on other trials of the campaign (issue 29)
EXPERIMENTERS = {"roll_rms_deg": 1.3, "pitch_rms_deg": 2.3}


def _load(urdf, hydro):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_setup(urdf, hydro)


def _scores(setup, data) -> dict:
    out = {}
    for d in data:
        if d.start_time is not None:
            out[d.name] = replay_scores(setup, d)[0]
    return out


def _mean(scores: dict, sensor: str = "mocap") -> dict:
    keys = ("roll_rms_deg", "pitch_rms_deg", "roll_still_rms_deg", "pitch_still_rms_deg")
    return {k: float(np.mean([s[sensor][k] for s in scores.values()])) for k in keys}


def leave_one_out(hand, data) -> dict:
    moving = [d for d in data if d.start_time is not None]
    scores, params, seconds = {}, {}, []
    for held in moving:
        t0 = time.perf_counter()
        fit = fit_rig(hand, [d for d in data if d.name != held.name], progress=lambda m: None)
        seconds.append(time.perf_counter() - t0)
        setup = replace(hand, vehicle=fit.vehicle, log=replace(hand.log, time_offset=fit.time_offset))
        scores[held.name] = replay_scores(setup, _shifted(held, hand, fit.time_offset))[0]
        params[held.name] = {e.name: e.value for e in fit.estimates} | {
            "vehicle.buoyancy": fit.vehicle.buoyancy, "vehicle.cb[0]": fit.vehicle.cb[0],
            "vehicle.cb[1]": fit.vehicle.cb[1]}
        s = scores[held.name]["mocap"]
        print(f"  left out {held.name}: roll {s['roll_rms_deg']:.2f}, pitch {s['pitch_rms_deg']:.2f} deg "
              f"(still {s['roll_still_rms_deg']:.2f}, {s['pitch_still_rms_deg']:.2f}); fit {seconds[-1]:.0f} s", flush=True)
    names = list(next(iter(params.values())))
    values = np.array([[p[n] for n in names] for p in params.values()])
    k = len(values)
    jack = {n: {"mean": float(values[:, i].mean()),
                "jackknife_std_error": float(np.sqrt((k - 1) / k * np.sum((values[:, i] - values[:, i].mean()) ** 2)))}
            for i, n in enumerate(names)}
    return {"scores": scores, "parameters": params, "jackknife": jack, "fit_seconds": seconds}


def _shifted(trial, hand, offset):
    """The trial's joint times moved by the fitted clock offset (the sidecar's time_offset read the log)."""
    d = offset - hand.log.time_offset
    return replace(trial, joints=replace(trial.joints, t=trial.joints.t + d)) if d else trial


def baselines(hand, data) -> dict:
    """What the arm-still baselines show: each sensor's attitude, its spread and drift over the record, and the
    centre of buoyancy the static step gets from their rest windows alone against from every rest window."""
    from codegen.identification import rig
    from codegen.simulation.prescribed import smoothed
    out = {}
    for d in (d for d in data if d.start_time is None):
        entry = {"duration_s": float(d.joints.t[-1] - d.joints.t[0])}
        for key, sensor, valid in (("imu", d.imu, None), ("mocap", d.mocap, d.mocap_valid)):
            keep = np.ones(len(sensor.t), bool) if valid is None else valid
            for name in ("roll", "pitch"):
                x, t = getattr(sensor, name)[keep], sensor.t[keep]
                entry[f"{key}_{name}"] = {"mean_deg": float(np.degrees(x.mean())), "std_deg": float(np.degrees(x.std())),
                                          "drift_deg_per_min": float(np.degrees(np.polyfit(t, x, 1)[0]) * 60)}
        out[d.name] = entry
    affine = rig.reaction_affine(hand)
    veh = replace(hand.vehicle, buoyancy=rig.heave_buoyancy(hand, data)["buoyancy_N"])
    for label, subset in (("baselines only", [d for d in data if d.start_time is None]), ("every rest window", data)):
        rests = []
        for d in subset:
            motion = smoothed(d.joints.t, d.joints.q)
            for lo, hi in rig.rest_windows(d, motion):
                k = (d.imu.t >= lo) & (d.imu.t <= hi)
                rests.append((motion(np.array([0.5 * (lo + hi)]))[0][:, 0], float(d.imu.roll[k].mean()),
                              float(d.imu.pitch[k].mean())))
        cb, info = rig.static_cb(hand, veh, affine, rests)
        out[f"cb from {label}"] = {"cb_m": cb.tolist(), **info}
    return out


def _with_vehicle(hand: str, example: str) -> str:
    """The hand sidecar with the BlueROV2 example's vehicle values (no fixed bodies), the mount kept."""
    keys = ("mass", "inertia", "cg", "cb", "buoyancy", "added_mass", "linear_damping", "quadratic_damping")
    lines, ex = hand.splitlines(), example.splitlines()
    start = lines.index("[vehicle]")
    end = next(k for k in range(start + 1, len(lines)) if lines[k].startswith("[["))
    values = [next(l for l in ex if l.startswith(f"{k} =")) for k in keys]
    mount = [l for l in lines[start:end] if l.startswith("mount_")]
    thrusters = lines[next(k for k in range(len(lines)) if lines[k] == "[[vehicle.thruster]]"):]
    return "\n".join(lines[:start] + ["[vehicle]"] + values + mount + [""] + thrusters) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="docs/figures/pool.json")
    ap.add_argument("--only", action="append", choices=PARTS)
    args = ap.parse_args()
    parts = args.only or list(PARTS)
    out_path = Path(args.out)
    result = json.loads(out_path.read_text()) if out_path.exists() else {}
    hand = _load(URDF, HAND)
    trials = read_trials(TRIALS)
    data = [load_trial(hand, t) for t in trials]
    result["trials"] = [d.name for d in data if d.start_time is not None]
    result["baselines"] = [d.name for d in data if d.start_time is None]
    result["left_out_share"] = {d.name: float(1 - d.mocap_valid.mean()) for d in data if d.mocap is not None}
    result["experimenters"] = EXPERIMENTERS
    if "loo" in parts:
        print("leave one out (fit on the others, replay the one left out):", flush=True)
        result["leave_one_out"] = leave_one_out(hand, data)
    if "hand" in parts:
        result["hand"] = {"scores": _scores(hand, data)}
    if "fitted" in parts:
        result["fitted_in_sample"] = {"scores": _scores(_load(URDF, FITTED), data)}
    if "bluerov" in parts:
        with tempfile.TemporaryDirectory() as tmp:
            side = Path(tmp) / "alpha5_bluerov2.hydro.toml"
            side.write_text(BLUEROV[1].read_text() + BLUEROV_LOG)
            bluerov = _load(BLUEROV[0], side)
            result["bluerov_example"] = {"scores": _scores(bluerov, [load_trial(bluerov, t) for t in trials])}
    if "mixed" in parts:                        # the experimenters' arm and mount on the example's vehicle
        with tempfile.TemporaryDirectory() as tmp:
            side = Path(tmp) / "mixed.hydro.toml"
            side.write_text(_with_vehicle(HAND.read_text(), BLUEROV[1].read_text()))
            mixed = _load(URDF, side)
            result["hinsdale_arm_bluerov_vehicle"] = {"scores": _scores(mixed, data)}
    if "baselines" in parts:
        result["baselines_pin"] = baselines(hand, data)
    if "cost" in parts:
        t0 = time.perf_counter()
        fit_rig(hand, data, progress=lambda m: None)
        fit_s = time.perf_counter() - t0
        longest = max((d for d in data if d.start_time is not None), key=lambda d: d.joints.t[-1] - d.joints.t[0])
        t0 = time.perf_counter()
        replay_scores(_load(URDF, FITTED), longest)
        result["cost"] = {"fit_all_trials_s": fit_s, "replay_s": time.perf_counter() - t0, "replay_trial": longest.name,
                          "replay_trial_duration_s": float(longest.joints.t[-1] - longest.joints.t[0])}
    for key in ("leave_one_out", "hand", "fitted_in_sample", "bluerov_example", "hinsdale_arm_bluerov_vehicle"):
        if key in result:
            result[key]["mean"] = {s: _mean(result[key]["scores"], s) for s in ("mocap", "imu", "mocap_all_samples")}
    out_path.parent.mkdir(parents=True, exist_ok=True)
    out_path.write_text(json.dumps(result, indent=1, default=float) + "\n")
    for key in ("leave_one_out", "hand", "fitted_in_sample", "bluerov_example", "hinsdale_arm_bluerov_vehicle"):
        if key in result:
            m = result[key]["mean"]["mocap"]
            print(f"{key}: mean RMS roll {m['roll_rms_deg']:.3f}, pitch {m['pitch_rms_deg']:.3f} deg "
                  f"(still {m['roll_still_rms_deg']:.3f}, {m['pitch_still_rms_deg']:.3f})")
    print(f"wrote {out_path}")


if __name__ == "__main__":
    main()
