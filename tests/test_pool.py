"""The rig and the pool trials (issue "meet the pool", docs/hang-mode.md "The pool"): the shipped Hinsdale
rig replays a development trial from its unchanged file within 20 % of the benchmark's figure; the fit
recovers a known rig from trials the model made; the fast form of the model stays near the full one;
fixed bodies enter the vehicle's equations as closed forms say; bad trials and rig files are refused by
name with exit status 2 and nothing written."""
from __future__ import annotations

import gzip
import hashlib
import json
import re
import shutil
import warnings
from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from codegen.commands.cli import main
from codegen.description.load import load_setup
from codegen.description.recorded import read_joint_log, read_trials
from codegen.description.schema import ArmFileError
from codegen.identification.rig import OFFSET, SIM_PARAMETERS, Replays, RigFitError, heave_buoyancy, reaction_affine
from codegen.identification.rig_data import load_trial, score
from codegen.model import vehicle as vm
from codegen.model.passive import attitude_quaternion
from codegen.simulation.prescribed import IMU_COLUMNS, REPLAY_STEP, respond, smoothed

ROOT = Path(__file__).resolve().parents[1]
POOL = ROOT / "examples" / "pool"
URDF, HAND, FITTED, TRIALS = POOL / "hinsdale.urdf", POOL / "hinsdale_hand.hydro.toml", POOL / "hinsdale.hydro.toml", POOL / "trials.toml"
FIGURES = ROOT / "docs" / "figures" / "pool.json"
TRIAL = "traj024-0"                  # its joint-states file is in the repository unchanged (not compressed)
REPLAY_MARGIN = 1.2                  # the shipped rig's RMS on TRIAL may be at most 20 % above the benchmark's
STEP_TOL_DEG = 0.01                  # halving the replay's step moves roll and pitch by less than this
FROZEN_TOL_DEG = 0.25                # the fit's fast model against the full one on traj004-0 (0.21 seen)
RECOVER_REL = 0.05                   # the fitted first moment B cb_z - W cg_z against the one that made the trials (0.04 % seen)
CLOSED_FORM_TOL = 1e-12


def _setup(hydro=HAND):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_setup(URDF, hydro)


def _trial(name=TRIAL):
    return next(t for t in read_trials(TRIALS) if t.name == name)


def test_shipped_rig_replays_a_development_trial_from_its_unchanged_file(tmp_path):
    """python -m codegen run examples/pool/hinsdale.urdf --hydro examples/pool/hinsdale.hydro.toml
    --joint-log traj024-0_joint_states.csv: t, roll, pitch on the sensors' clock, scored as the benchmark."""
    js = POOL / "data" / f"{TRIAL}_joint_states.csv"
    assert hashlib.sha256(js.read_bytes()).hexdigest() == _provenance()[js.name], "not the recorded file"
    out = tmp_path / "out"
    assert main(["run", str(URDF), "--hydro", str(FITTED), "--joint-log", str(js), "--out", str(out)]) == 0
    with open(out / "vehicle_response.csv") as f:
        header = f.readline().strip().split(",")
    rows = np.loadtxt(out / "vehicle_response.csv", delimiter=",", skiprows=1)
    col = {c: rows[:, header.index(c)] for c in ("t", "roll", "pitch")}
    setup = _setup(FITTED)
    data = load_trial(setup, _trial())
    got = score(col["t"], col["roll"], col["pitch"], data.mocap, data.start_time, data.mocap_valid)
    bench = json.loads(FIGURES.read_text())["fitted_in_sample"]["scores"][TRIAL]["mocap"]
    for key in ("roll_rms_deg", "pitch_rms_deg"):
        assert got[key] <= REPLAY_MARGIN * bench[key], f"{TRIAL} {key}: {got[key]:.3f} deg, benchmark {bench[key]:.3f}"
        assert got[key] < got[key.replace("_rms", "_still_rms")], f"{TRIAL}: worse than a vehicle that does not move"


def _provenance() -> dict:
    """file name -> sha256 of the source's file, from examples/pool/data/README.md."""
    text = (POOL / "data" / "README.md").read_text()
    return {m.group(1): m.group(2) for m in re.finditer(r"`([\w.-]+\.csv)`[^\n]*?`([0-9a-f]{64})`", text)}


def test_copied_trials_are_the_recorded_files():
    """Every copied joint-state and IMU file is byte for byte the source's (gzip-compressed or not), as its
    sha256 in the data README says; motion capture keeps the source's rows and four of its columns."""
    sums = _provenance()
    for path in sorted((POOL / "data").glob("*.csv*")):
        raw = gzip.decompress(path.read_bytes()) if path.suffix == ".gz" else path.read_bytes()
        name = path.name.removesuffix(".gz")
        assert hashlib.sha256(raw).hexdigest() == sums[name], f"{path.name} differs from the sha256 in the README"


def test_halving_the_replay_step_moves_the_attitude_little():
    setup = _setup(FITTED)
    log = read_joint_log(POOL / "data" / f"{TRIAL}_joint_states.csv", setup.arm.n, setup.log)
    a = respond(setup, log.t, log.q)
    b = respond(setup, log.t, log.q, dt=REPLAY_STEP / 2)[::2]
    diff = np.degrees(np.abs(a[:, 8:10] - b[:len(a), 8:10]).max())
    assert np.allclose(a[:, 0], b[:len(a), 0]) and diff < STEP_TOL_DEG, f"{diff:.4f} deg"


def test_the_fast_model_stays_near_the_full_model_on_a_recorded_trial():
    """The fit's form (the arm's reaction affine in the vehicle's acceleration and gravity, evaluated along the
    log) against the replay's full model, the same vehicle, one recorded trial."""
    setup = _setup(FITTED)
    data = load_trial(setup, _trial("traj004-0"))
    replays = Replays(setup, [data], reaction_affine(setup), {data.name: smoothed(data.joints.t, data.joints.q)})
    run = replays.runs[0]
    values = np.array([_get(setup, p.name) for p in SIM_PARAMETERS[:OFFSET]])
    fast = replays.attitude(run, values)
    full = respond(setup, data.joints.t, data.joints.q)
    diff = max(np.degrees(np.abs(np.interp(run["grid"], full[:, 0], full[:, 8 + k]) - fast[:, k]).max()) for k in range(2))
    assert diff < FROZEN_TOL_DEG, f"fast vs full model: {diff:.3f} deg"


def _get(setup, name):
    from codegen.identification.rig import _get as get
    return get(setup.vehicle, name)


def _synthetic_trials(folder: Path, truth, names, seed):
    """The trials' recorded joint logs replayed by ``truth``: IMU at 20 Hz and motion capture at 100 Hz from
    the full model, with noise; the files in the [log] map's columns."""
    rng = np.random.default_rng(seed)
    rows = []
    for name in names:
        trial = _trial(name)
        shutil.copy(trial.joint_states, folder / trial.joint_states.name)
        log = read_joint_log(trial.joint_states, truth.arm.n, truth.log)
        r = respond(truth, log.t, log.q)
        col = {c: r[:, IMU_COLUMNS.index(c)] for c in IMU_COLUMNS}
        for kind, step, header in (("imu", 0.05, "time_secs,w_ori,x_ori,y_ori,z_ori,x_angvel,y_angvel,z_angvel"),
                                   ("mocap", 0.01, "time_secs,roll,pitch,z_pose")):
            t = np.arange(col["t"][0], col["t"][-1], step)
            at = {c: np.interp(t, col["t"], col[c]) for c in col}
            noise = lambda: rng.normal(0.0, np.radians(0.05), len(t))
            if kind == "imu":
                q = attitude_quaternion(at["roll"] + noise(), at["pitch"] + noise(), at["yaw"])
                data = np.column_stack([t, *q, at["gyro_x"], at["gyro_y"], at["gyro_z"]])
            else:
                data = np.column_stack([t, at["roll"] + noise(), at["pitch"] + noise(), at["z"]])
            np.savetxt(folder / f"{name}_{kind}.csv", data, delimiter=",", header=header, comments="")
        rows.append(f'[[trial]]\nname = "{name}"\njoint_states = "{trial.joint_states.name}"\nimu = "{name}_imu.csv"\n'
                    f'mocap = "{name}_mocap.csv"\nstart_time = {trial.start_time}\n')
    (folder / "trials.toml").write_text("\n".join(rows))
    return folder / "trials.toml"


def test_fit_recovers_the_rig_that_made_the_trials(tmp_path):
    """Trials made by the full model with a known vehicle (the hand calibration with a stiffer restoring
    moment and more roll damping), then identify-rig from the hand calibration: the stiffness comes back."""
    hand = _setup(HAND)
    cb_z = hand.vehicle.cb[2] * 1.25
    truth = replace(hand, vehicle=replace(hand.vehicle, cb=(*hand.vehicle.cb[:2], cb_z)))
    trials = _synthetic_trials(tmp_path, truth, ["traj024-0", "traj019-3", "traj030-0"], seed=29)
    out = tmp_path / "rig"
    assert main(["identify-rig", str(URDF), "--hydro", str(HAND), "--trials", str(trials), "--out", str(out)]) == 0
    result = json.loads((out / "rig_identification.json").read_text())
    fitted = load_setup(URDF, out / "hinsdale_identified.hydro.toml").vehicle
    # the first moment B cb_z - W cg_z is what the trials determine (the buoyancy comes from the heave drift)
    moment = lambda v: v.buoyancy * v.cb[2] - v.mass * v.cg[2]
    rel = abs(moment(fitted) / moment(truth.vehicle) - 1)
    assert rel < RECOVER_REL, f"first moment {moment(fitted):.5g} N m, the trials were made with {moment(truth.vehicle):.5g}"
    assert result["mean_rms_deg"]["mocap"]["roll_rms_deg"] < 0.2, result["mean_rms_deg"]


def test_identify_rig_with_no_moving_trial_fails_and_writes_nothing(tmp_path):
    trials = tmp_path / "trials.toml"
    base = next(t for t in read_trials(TRIALS) if t.start_time is None)
    trials.write_text(f'[[trial]]\nname = "still"\njoint_states = "{base.joint_states}"\nimu = "{base.imu}"\n'
                      f'mocap = "{base.mocap}"\n')
    out = tmp_path / "rig"
    assert main(["identify-rig", str(URDF), "--hydro", str(HAND), "--trials", str(trials), "--out", str(out)]) == 1
    assert not out.exists()


def test_an_unstable_vehicle_is_refused():
    """A centre of buoyancy below the centre of mass: the fit's physical check refuses the trim."""
    from codegen.identification.rig import _check_physical
    setup = _setup(HAND)
    data = load_trial(setup, _trial())
    upside = replace(setup.vehicle, cb=(setup.vehicle.cb[0], setup.vehicle.cb[1], -0.05))
    setup = replace(setup, vehicle=upside)
    replays = Replays(setup, [data], reaction_affine(setup), {data.name: smoothed(data.joints.t, data.joints.q)})
    values = np.array([_get(setup, p.name) for p in SIM_PARAMETERS[:OFFSET]] + [0.0])
    with pytest.raises(RigFitError, match="not stable"):
        _check_physical(upside, replays, values)


def test_fixed_bodies_are_point_masses_and_buoyancies_in_the_vehicle():
    """[[vehicle.body]] against the closed form: M_RB gains m [[1, -S(r)], [S(r), -S(r)^2]] per body and the
    restoring wrench its weight at com and buoyancy at cob."""
    setup = _setup(HAND)
    veh = setup.vehicle
    bare = replace(veh, bodies=())
    m = veh.rigid_mass_matrix() - bare.rigid_mass_matrix()
    expect = np.zeros((6, 6))
    for b in veh.bodies:
        s = np.array([[0, -b.com[2], b.com[1]], [b.com[2], 0, -b.com[0]], [-b.com[1], b.com[0], 0]])
        expect += b.mass * np.block([[np.eye(3), -s], [s, -s @ s]])
    assert np.abs(m - expect).max() < CLOSED_FORM_TOL
    rot = np.array(vm.quat_rotation(attitude_quaternion(0.2, -0.1, 0.3)))
    up = rot.T @ np.array([0.0, 0.0, 1.0])
    extra = np.array(vm.restoring(veh, ca.DM(rot)) - vm.restoring(bare, ca.DM(rot))).ravel()
    force = sum((b.buoyancy - b.mass * vm.G) * up for b in veh.bodies)
    moment = sum(np.cross(b.com, -b.mass * vm.G * up) + np.cross(b.cob, b.buoyancy * up) for b in veh.bodies)
    assert np.abs(extra - np.concatenate([force, moment])).max() < CLOSED_FORM_TOL * 1e3


def test_recorded_logs_map_columns_offsets_and_signs(tmp_path):
    setup = _setup(HAND)
    js = POOL / "data" / f"{TRIAL}_joint_states.csv"
    log = read_joint_log(js, setup.arm.n, setup.log)
    raw = np.genfromtxt(js, delimiter=",", names=True)
    assert np.array_equal(log.q[:, 0], raw["axis_e_pos"] - 3.07) and np.array_equal(log.q[:, 3], raw["axis_b_pos"] - 2.879)
    gz = tmp_path / "x.csv.gz"
    gz.write_bytes(gzip.compress(js.read_bytes()))
    assert np.array_equal(read_joint_log(gz, setup.arm.n, setup.log).q, log.q)
    flipped = replace(setup.log, joints=(replace(setup.log.joints[0], sign=-1.0), *setup.log.joints[1:]))
    assert np.array_equal(read_joint_log(js, setup.arm.n, flipped).q[:, 0], -(raw["axis_e_pos"] - 3.07))


def test_recorded_start_begins_at_the_imus_attitude(tmp_path):
    setup = _setup(FITTED)
    trial = _trial()
    out = tmp_path / "out"
    assert main(["run", str(URDF), "--hydro", str(FITTED), "--joint-log", str(trial.joint_states), "--imu",
                 str(trial.imu), "--start", "recorded", "--out", str(out)]) == 0
    rows = np.loadtxt(out / "vehicle_response.csv", delimiter=",", skiprows=1)
    data = load_trial(setup, trial)
    t0 = data.joints.t[0]
    assert abs(rows[0, IMU_COLUMNS.index("roll")] - np.interp(t0, data.imu.t, data.imu.roll)) < 1e-9
    assert abs(rows[0, IMU_COLUMNS.index("pitch")] - np.interp(t0, data.imu.t, data.imu.pitch)) < 1e-9
    assert abs(rows[0, IMU_COLUMNS.index("gyro_x")] - np.interp(t0, data.imu.t, data.imu.rate[:, 0])) < 1e-9


# -- bad inputs: exit 2, named, nothing written ------------------------------------------------------

def _joint_file(tmp_path, edit) -> Path:
    lines = (POOL / "data" / f"{TRIAL}_joint_states.csv").read_text().splitlines()
    path = tmp_path / "bad_joint_states.csv"
    path.write_text("\n".join(edit(lines)) + "\n")
    return path


BAD_LOGS = {
    "missing column": (lambda l: [l[0].replace("axis_c_pos", "axis_x_pos")] + l[1:], "axis_c_pos"),
    "time goes backwards": (lambda l: l[:10] + [l[12], l[11]] + l[13:], "goes backwards"),
    "time repeats": (lambda l: l[:10] + [l[10], l[10]] + l[12:], "repeats"),
    "too short": (lambda l: l[:4], "at least"),
    "not a number": (lambda l: l[:5] + [l[5].replace(l[5].split(",")[2], "abc", 1)] + l[6:], "not a number"),
}


@pytest.mark.parametrize("case", BAD_LOGS)
def test_bad_joint_log_is_refused_by_name(tmp_path, case, capsys):
    edit, words = BAD_LOGS[case]
    out = tmp_path / "out"
    assert main(["run", str(URDF), "--hydro", str(FITTED), "--joint-log", str(_joint_file(tmp_path, edit)),
                 "--out", str(out)]) == 2
    assert words in capsys.readouterr().err and not out.exists()


def _sidecar(tmp_path, old, new) -> Path:
    text = HAND.read_text()
    assert old in text, old
    path = tmp_path / "side.hydro.toml"
    path.write_text(text.replace(old, new, 1))
    return path


BAD_SIDECARS = {
    "unmapped joint": ('[[log.joint]]\nname = "axis_b"\ncolumn = "axis_b_pos"\noffset = 2.879\n', "", "axis_b has no column"),
    "wrong joint name": ('name = "axis_d"', 'name = "axis_x"', "log.joint[1].name"),
    "bad sign": ('[[log.joint]]\nname = "axis_d"', '[[log.joint]]\nsign = 2\nname = "axis_d"', "log.joint[1].sign"),
    "body without mass or volume": ('mass = 0.341\nvolume = 0.202e-3\n', '', "vehicle.body[7].mass"),
    "negative body mass": ('mass = 0.341', 'mass = -0.341', "vehicle.body[7].mass"),
    "body without com": ('mass = 0.341\nvolume = 0.202e-3\ncom = [0.175, -0.11565, 0.002]', 'mass = 0.341',
                         "vehicle.body[7].com"),
    "two bodies of one name": ('name = "foam right"', 'name = "foam left"', "vehicle.body[6].name"),
    "unknown body key": ('name = "DVL"', 'name = "DVL"\ncolour = "yellow"', "vehicle.body[3].colour"),
    "quaternion of 3": ('quaternion = ["w_ori", "x_ori", "y_ori", "z_ori"]', 'quaternion = ["w_ori", "x_ori", "y_ori"]',
                        "log.imu.quaternion"),
}


@pytest.mark.parametrize("case", BAD_SIDECARS)
def test_bad_rig_sidecar_is_refused_by_name(tmp_path, case, capsys):
    old, new, words = BAD_SIDECARS[case]
    side = _sidecar(tmp_path, old, new)
    with pytest.raises(ArmFileError, match=words.replace("[", r"\[").replace("]", r"\]")):
        load_setup(URDF, side)
    out = tmp_path / "out"
    assert main(["run", str(URDF), "--hydro", str(side), "--joint-log",
                 str(POOL / "data" / f"{TRIAL}_joint_states.csv"), "--out", str(out)]) == 2
    assert words in capsys.readouterr().err and not out.exists()


def _trials_text(joint_states=None, start=None) -> str:
    t = _trial()
    return (f'[[trial]]\nname = "{TRIAL}"\njoint_states = "{joint_states or t.joint_states}"\nimu = "{t.imu}"\n'
            f'mocap = "{t.mocap}"\nstart_time = {start or t.start_time}\n')


BAD_TRIALS = {
    "unknown trial": (_trials_text(), ["--trial", "traj999-0"], "traj999-0"),
    "missing file": (_trials_text(joint_states="nowhere.csv"), [], "an existing file"),
    "shorter than the window": (_trials_text(start=14.8), [], "shorter than trial"),
    "no such field": (_trials_text() + 'colour = "red"\n', [], "trial[0].colour"),
}


@pytest.mark.parametrize("case", BAD_TRIALS)
def test_bad_trials_are_refused_by_name(tmp_path, case, capsys):
    text, extra, words = BAD_TRIALS[case]
    trials = tmp_path / "trials.toml"
    trials.write_text(text)
    out = tmp_path / "rig"
    assert main(["identify-rig", str(URDF), "--hydro", str(HAND), "--trials", str(trials), "--out", str(out)] + extra) == 2
    assert words in capsys.readouterr().err and not out.exists()


def test_heave_drift_gives_the_buoyancy_of_the_steady_speed():
    """B - W = D_l v + D_q |v| v at the recorded mean vertical speed (closed form for one trial)."""
    setup = _setup(HAND)
    data = load_trial(setup, _trial())
    h = heave_buoyancy(setup, [data])
    v = h["speeds_m_s"][TRIAL]
    veh, arm = setup.vehicle, setup.arm
    wet = sum(l.mass for l in arm.links) * vm.G - arm.fluid.density * vm.G * sum(l.volume for l in arm.links)
    net = veh.linear_damping[2] * v + veh.quadratic_damping[2] * abs(v) * v
    expect = net + veh.dry_mass() * vm.G + wet - (veh.total_buoyancy() - veh.buoyancy)
    assert abs(h["buoyancy_N"] - expect) < 1e-9 and 0.0 < v < 0.1
