"""Hang mode: the [vehicle] section, Fossen's vehicle terms against closed forms, the coupled solve
against the independent rnea / base_wrench functions, and a short closed loop."""
from __future__ import annotations

import warnings
from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import codegen
from codegen.description.load import default_setup, load_setup
from codegen.description.schema import ArmFileError
from codegen.description.vehicle import rpy_matrix
from codegen.model import vehicle as vm
from codegen.model.drives import rotor_torque
from codegen.model.plant import true_arm
from codegen.model.station import SATURATED_SHARE, allocation, station_keeper
from codegen.simulation.closed_loop import RUNS
from codegen.simulation.hang import HangFunctions, hang_columns, hang_ode, simulate_hang
from codegen.simulation.trajectory import Reference, reference

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "vehicles" / "puma3_hang.toml"
CONSERVATION_TOL = 1e-9      # relative drift of the world momenta over the integration
CLOSED_FORM_TOL = 1e-12      # N m, restoring moment against W BG sin(phi)
RESIDUAL_TOL = 1e-8          # N, N m: the coupled solution in the independent equations


@pytest.fixture(scope="module")
def setup():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_setup(EXAMPLE)


def _text_with(vehicle_lines: str) -> str:
    text = EXAMPLE.read_text()
    return text.replace("[vehicle]\n", "[vehicle]\n" + vehicle_lines, 1)


def _load_text(tmp_path, text):
    path = tmp_path / "arm.toml"
    path.write_text(text)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_setup(path)


def test_default_arm_has_no_vehicle():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert default_setup().vehicle is None


@pytest.mark.parametrize("change, field", [
    (("mass = 210.94", "mass = -1.0"), "vehicle.mass"),
    (("linear_damping = [135.4, 0.0, 326.1, 0.0, 62.5, 0.0]", "linear_damping = [1.0, 2.0]"), "vehicle.linear_damping"),
    (("added_mass = [99.4, 111.3, 291.9, 18.5, 13.2, 21.7]", "added_mass = [99.4, -111.3, 291.9, 18.5, 13.2, 21.7]"),
     "vehicle.added_mass"),
    (("mount_rpy = [0.0, 0.0, 0.0]", "mount_rpy = [0.0, 0.0, 0.0]\nmount_ryp = 1"), "vehicle.mount_ryp"),
    (("f_min = -628.1\n", "f_min = 5.0\n"), "vehicle.thruster[0].f_min"),
])
def test_bad_vehicle_fields_name_the_field(tmp_path, change, field):
    text = EXAMPLE.read_text().replace(*change, 1)
    assert text != EXAMPLE.read_text()
    with pytest.raises(ArmFileError, match=field.replace("[", r"\[").replace("]", r"\]")):
        _load_text(tmp_path, text)


def test_thrusters_must_reach_every_axis(tmp_path):
    text = EXAMPLE.read_text()
    flat = text.replace("direction = [0.0, 0.0, 1.0]", "direction = [1.0, 0.0, 0.0]")
    with pytest.raises(ArmFileError, match="rank 6"):
        _load_text(tmp_path, flat)


def _bare(setup, **changes):
    """The example vehicle neutrally buoyant with CG = CB at the origin, no damping, unless changed."""
    v = replace(setup.vehicle, buoyancy=setup.vehicle.mass * vm.G, cg=(0.0, 0.0, 0.0), cb=(0.0, 0.0, 0.0),
                linear_damping=(0.0,) * 6, quadratic_damping=(0.0,) * 6)
    return replace(v, **changes)


def _vehicle_ode(veh):
    """The free vehicle (no thrust, no arm): (p, quat, nu) -> derivative."""
    x = ca.SX.sym("x", 13)
    quat, nu = x[3:7], x[7:]
    rot = vm.quat_rotation(quat)
    dnu = ca.solve(ca.DM(vm.mass_matrix(veh)), vm.free_wrench(veh, nu, rot))
    return ca.Function("f", [x], [ca.vertcat(ca.mtimes(rot, nu[:3]), vm.quat_rate(quat, nu[3:]), dnu)])


def _world_momenta(veh, x):
    rot = vm.quat_rotation(x[3:7] / np.linalg.norm(x[3:7]))
    ph = vm.mass_matrix(veh) @ x[7:]
    p_w = rot @ ph[:3]
    return p_w, rot @ ph[3:] + np.cross(x[:3], p_w)


def test_free_vehicle_keeps_its_momentum(setup):
    """Neutral, CG = CB, no damping: Kirchhoff's equations keep the world impulse and its moment
    about the world origin (M_RB with an off-origin CG and the 6x6 added mass both included)."""
    veh = _bare(setup, cg=(0.02, -0.01, 0.03), cb=(0.02, -0.01, 0.03),
                added_mass=tuple(tuple(r) for r in np.diag(setup.vehicle.added_mass) * np.eye(6)
                                 + 3.0 * (np.eye(6, k=1) + np.eye(6, k=-1))))
    f = _vehicle_ode(veh)
    x = np.concatenate([[0.1, -0.2, 0.3], [1.0, 0, 0, 0], [0.3, -0.2, 0.1, 0.4, -0.5, 0.6]])
    p0, h0 = _world_momenta(veh, x)
    dt = 1e-3
    for _ in range(2000):
        k1 = np.array(f(x)).ravel(); k2 = np.array(f(x + dt / 2 * k1)).ravel()
        k3 = np.array(f(x + dt / 2 * k2)).ravel(); k4 = np.array(f(x + dt * k3)).ravel()
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    p1, h1 = _world_momenta(veh, x)
    assert np.linalg.norm(x[7:]) > 0.1
    dp, dh = np.linalg.norm(p1 - p0) / np.linalg.norm(p0), np.linalg.norm(h1 - h0) / np.linalg.norm(h0)
    assert dp < CONSERVATION_TOL and dh < CONSERVATION_TOL, f"impulse drift {dp:.2e}, moment drift {dh:.2e}"


@pytest.mark.parametrize("phi", [0.01, 0.05, 0.3])
def test_restoring_moment_is_metacentric(setup, phi):
    """B = W, CB a distance BG above the CG: roll moment -W BG sin(phi), no force."""
    bg = 0.05
    veh = _bare(setup, cg=(0.0, 0.0, -bg))
    rot = ca.DM(rpy_matrix((phi, 0.0, 0.0)))
    g = np.array(vm.restoring(veh, rot)).ravel()
    w = veh.mass * vm.G
    assert abs(g[3] + w * bg * np.sin(phi)) < CLOSED_FORM_TOL, f"roll moment {g[3]} vs {-w * bg * np.sin(phi)}"
    assert np.abs(g[:3]).max() < CLOSED_FORM_TOL and abs(g[4]) < CLOSED_FORM_TOL and abs(g[5]) < CLOSED_FORM_TOL


def test_coriolis_does_no_work():
    rng = np.random.default_rng(3)
    for _ in range(20):
        a = rng.normal(size=(6, 6))
        m = a @ a.T
        nu = rng.normal(size=6)
        power = float(nu @ np.array(vm.coriolis(m, ca.DM(nu))).ravel())
        assert abs(power) < 1e-12 * np.abs(m).max() * nu @ nu, f"nu^T C(nu) nu = {power}"


def test_allocation_exact_inside_and_clipped_outside(setup):
    """The loop's (and the generated C's) allocation: exact inside the limits, clipped outside, the
    lost wrench's norm and the saturation flag against numpy (pseudo-inverse, thrust_share)."""
    veh = setup.vehicle
    t = veh.configuration()
    alloc = allocation(veh, "x")
    small = np.array([50.0, -30.0, 80.0, 5.0, -4.0, 3.0])
    f, lost, saturated = (np.array(v).ravel() for v in alloc(small))
    assert np.abs(t @ f - small).max() < 1e-9 and lost[0] < 1e-9 and saturated[0] == 0.0
    assert np.abs(f - np.linalg.pinv(t) @ small).max() < 1e-9
    big = 50 * small
    f, lost, saturated = (np.array(v).ravel() for v in alloc(big))
    hi, lo = np.array([th.f_max for th in veh.thrusters]), np.array([th.f_min for th in veh.thrusters])
    assert np.all(f <= hi) and np.all(f >= lo) and lost[0] > 100.0
    assert abs(lost[0] - np.linalg.norm(big - t @ f)) < 1e-9
    assert saturated[0] == 1.0 and np.abs(vm.thrust_share(veh, f)).max() >= SATURATED_SHARE


def test_station_keeper_against_its_formula(setup):
    """station_keeper against the PID written out with scipy's rotations (independent quaternion code)."""
    from scipy.spatial.transform import Rotation
    veh, ts = setup.vehicle, setup.controller.control_period
    rng = np.random.default_rng(3)
    keeper = station_keeper(veh, ts, "x")
    sk = veh.station_keeping
    for _ in range(5):
        rot = Rotation.from_rotvec(0.3 * rng.normal(size=3))
        ref_rot = Rotation.from_rotvec(0.1 * rng.normal(size=3))
        p, p_ref, nu, integral, arm = (rng.normal(size=k) for k in (3, 3, 6, 6, 6))
        x, y, z, w = rot.as_quat()
        rx, ry, rz, rw = ref_rot.as_quat()
        wrench, integral_next = (np.array(v).ravel() for v in keeper(p, [w, x, y, z], nu, integral, p_ref,
                                                                       [rw, rx, ry, rz], arm))
        r = rot.as_matrix()
        e_q = (rot.inv() * ref_rot).as_quat()
        e = np.concatenate([r.T @ (p_ref - p), 2 * np.sign(e_q[3]) * e_q[:3]])
        up = r.T @ [0.0, 0.0, 1.0]
        f_w, f_b = -veh.mass * vm.G * up, veh.buoyancy * up
        restoring = np.concatenate([f_w + f_b, np.cross(veh.cg, f_w) + np.cross(veh.cb, f_b)])
        want_integral = integral + ts * e
        want = np.array(sk.k_p) * e + np.array(sk.k_i) * want_integral - np.array(sk.k_d) * nu - restoring - arm
        assert np.abs(integral_next - want_integral).max() < 1e-12, integral_next - want_integral
        assert np.abs(wrench - want).max() < 1e-9 * (1 + np.abs(want).max()), wrench - want


def test_coupled_solve_satisfies_the_independent_equations(setup):
    """The coupled (qdd, nu') of hang_ode, level vehicle, put into codegen.inverse_dynamics and
    codegen.base_wrench (built independently of the hang module) leave no residual."""
    arm, veh = setup.arm, setup.vehicle
    plant, _ = true_arm(arm, setup.scenario)
    n = arm.n
    ode = hang_ode(setup)
    rnea, wrench = codegen.inverse_dynamics(plant), codegen.base_wrench(plant)
    rng = np.random.default_rng(7)
    i_p = np.array([l.drive.i_p for l in arm.links]); j = np.array([l.drive.J for l in arm.links])
    nu_s, nud_s = ca.SX.sym("nu", 6), ca.SX.sym("nud", 6)
    motion = ca.Function("m", [nu_s, nud_s], list(vm.mount_motion(veh, nu_s, nud_s)))
    f0s, n0s = ca.SX.sym("f0", 3), ca.SX.sym("n0", 3)
    react = ca.Function("r", [f0s, n0s], [vm.mount_wrench(veh, f0s, n0s)])
    rot_s, nu2 = ca.SX.sym("R", 3, 3), ca.SX.sym("nu", 6)
    free = ca.Function("g", [nu2, rot_s], [vm.free_wrench(veh, nu2, rot_s)])
    x2s, cur, fr = ca.SX.sym("x2", n), ca.SX.sym("I", n), ca.SX.sym("c", n)
    rotor = ca.Function("t", [x2s, cur, fr], [rotor_torque(plant, x2s, cur, fr, 1.0)])
    for _ in range(5):
        q, qd, current = rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)
        nu = rng.normal(size=6) * 0.3
        f = rng.uniform(-100, 100, size=len(veh.thrusters))
        x = np.concatenate([q, qd, current, [0.1, 0.2, -0.1], [1.0, 0, 0, 0], nu])
        xdot, nud, _ = (np.array(v).ravel() for v in ode(x, np.zeros(n), f, 1.0))
        qdd = xdot[n:2 * n]
        base = [np.array(v).ravel() for v in motion(nu, nud)]
        x2 = i_p * qd
        coulomb = np.array([l.drive.M_fr for l in arm.links]) * np.tanh(x2 / setup.scenario.friction_speed)
        drive = i_p * np.array(rotor(x2, current, coulomb)).ravel()
        arm_res = np.array(rnea(q, qd, qdd, *base)).ravel() + j * i_p ** 2 * qdd - drive
        f0, n0 = (np.array(v).ravel() for v in wrench(q, qd, qdd, *base))
        veh_res = (vm.mass_matrix(veh) @ nud - np.array(free(nu, np.eye(3))).ravel() - veh.configuration() @ f
                   - np.array(react(f0, n0)).ravel())
        assert np.abs(arm_res).max() < RESIDUAL_TOL, f"arm residual {arm_res}"
        assert np.abs(veh_res).max() < RESIDUAL_TOL, f"vehicle residual {veh_res}"


def test_station_keeping_holds_better_than_passive(setup):
    """0.3 s of the extended run: station keeping keeps the vehicle nearer its start than thrusters off,
    and the gripper error stays at the fixed-base loop's scale (tens of mm at most)."""
    ref = reference(setup)
    k = 3000
    short = Reference(ref.t[:k], ref.q[:k], ref.qd[:k], ref.qdd[:k], ref.p[:k])
    fns = HangFunctions.of(setup)
    cols = hang_columns(setup.arm.n, len(setup.vehicle.thrusters))
    logs = {m: simulate_hang(setup, short, RUNS[3], m, fns) for m in ("station", "passive")}

    def attitude(log):
        return np.abs(log[:, [cols.index(c) for c in ("roll", "pitch", "yaw")]]).max()
    assert np.all(np.isfinite(logs["station"])) and np.all(np.isfinite(logs["passive"]))
    assert attitude(logs["station"]) < attitude(logs["passive"]), \
        f"attitude: station {attitude(logs['station'])} rad vs passive {attitude(logs['passive'])} rad"
    assert logs["station"][:, cols.index("err_mm")].max() < 50.0


FAST = Path(__file__).resolve().parents[1] / "examples" / "trajectories" / "puma3_fast.toml"
ALPHA = Path(__file__).resolve().parents[1] / "examples" / "vehicles"


def test_hang_plan_slows_down_to_the_margin(setup, tmp_path):
    """--method uniform: the fast move needs more than 0.8 of a thruster's limit; the re-timed file, read back, needs at
    most 0.8 everywhere, and only just (the slow-down is the smallest to K_TOL)."""
    from codegen.commands.hang_plan import hang_plan
    from codegen.simulation.hang_plan import K_TOL
    out = tmp_path / "fast_hang.toml"
    r = hang_plan(setup, str(FAST), 0.8, out, method="uniform")
    assert r["demand_before"] > 0.8, f"the example move needs only {r['demand_before']:.3f}: no test of the plan"
    assert r["demand_after"] <= 0.8, f"re-timed demand {r['demand_after']:.4f} above the margin"
    assert r["demand_after"] > 0.8 * (1 - 3 * K_TOL) ** 2, f"slowed down more than needed: {r['demand_after']:.4f}"
    assert r["duration_after_s"] > r["duration_before_s"]
    text = out.read_text()
    assert "kind = \"joint\"" in text and out.with_suffix(".csv").exists()


def test_hang_plan_refuses_an_arm_file_without_vehicle(tmp_path):
    from codegen.commands.cli import main
    code = main(["hang-plan", "--trajectory", str(FAST), "--out", str(tmp_path / "x.toml")])
    assert code == 2 and not (tmp_path / "x.toml").exists()


def test_prescribed_mode_agrees_with_the_coupled_plant(setup):
    """Given the coupled plant's qdd, the prescribed-joint vehicle equation gives the same nu'."""
    from codegen.simulation.prescribed import vehicle_ode
    n = setup.arm.n
    ode, veh_ode = hang_ode(setup), vehicle_ode(setup)
    rng = np.random.default_rng(11)
    for _ in range(5):
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        x = np.concatenate([rng.normal(size=3 * n), rng.normal(size=3), quat, 0.3 * rng.normal(size=6)])
        f = rng.uniform(-200, 200, size=len(setup.vehicle.thrusters))
        xdot, nud, _ = (np.array(v).ravel() for v in ode(x, np.zeros(n), f, 1.0))
        s = x[3 * n:]
        nud2 = np.array(veh_ode(s, x[:n], x[n:2 * n], xdot[n:2 * n], f)[1]).ravel()
        assert np.abs(nud - nud2).max() < RESIDUAL_TOL * (1 + np.abs(nud).max()), f"{nud} vs {nud2}"


def test_alpha5_still_arm_keeps_the_trimmed_vehicle_still():
    """The Alpha 5-class arm held still on the passive BlueROV2 Heavy at its trim attitude: no motion
    (the trim balances the moments, the buoyancy the weights), to integration round-off."""
    from codegen.simulation.prescribed import IMU_COLUMNS, respond
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = load_setup(ALPHA / "alpha5.urdf", ALPHA / "alpha5_bluerov2.hydro.toml")
    arm = s.arm                          # exactly neutral (the file's trim is rounded to 0.1 N)
    wet = sum(l.mass for l in arm.links) - arm.fluid.density * sum(l.volume for l in arm.links)
    s = replace(s, vehicle=replace(s.vehicle, buoyancy=(s.vehicle.mass + wet) * vm.G))
    t = np.linspace(0.0, 1.0, 51)
    q = np.tile([1.0, 0.5, 0.5, 1.0, 0.0], (len(t), 1))
    r = respond(s, t, q, dt=5e-3)
    gyro = r[:, [IMU_COLUMNS.index(c) for c in ("gyro_x", "gyro_y", "gyro_z")]]
    pitch = r[:, IMU_COLUMNS.index("pitch")]
    assert abs(pitch[0]) > 0.05, "the arm's static moment should tilt the soft vehicle"
    assert np.abs(gyro).max() < 1e-6 and np.abs(pitch - pitch[0]).max() < 1e-6, \
        f"gyro {np.abs(gyro).max():.2e} rad/s, pitch change {np.abs(pitch - pitch[0]).max():.2e} rad"


def test_run_vehicle_needs_the_section(tmp_path):
    from codegen.commands.cli import main
    assert main(["run", "--vehicle", "--out", str(tmp_path / "r")]) == 2
    assert not (tmp_path / "r").exists()


def test_buoyancy_or_volume_not_both(tmp_path):
    text = EXAMPLE.read_text().replace("buoyancy = 2073.8", "buoyancy = 2073.8\nvolume = 0.2", 1)
    with pytest.raises(ArmFileError, match="vehicle.volume"):
        _load_text(tmp_path, text)
    s = _load_text(tmp_path, EXAMPLE.read_text().replace("buoyancy = 2073.8", "volume = 0.2", 1))
    assert abs(s.vehicle.buoyancy - s.arm.fluid.density * 9.81 * 0.2) < 1e-9


def test_joint_log_gives_the_vehicle_response(tmp_path):
    """run --joint-log: a CSV of the passive vehicle's response, one row per replay step; a log with
    the wrong header is a usage error (exit 2) and writes nothing."""
    from codegen.commands.cli import main
    from codegen.simulation.prescribed import IMU_COLUMNS, REPLAY_STEP
    t = np.linspace(0.0, 0.5, 26)
    q = np.column_stack([1.0 + 0.4 * t, 0.5 + 0 * t, 0.5 + 0.2 * t, 1.0 + 0 * t, 0 * t])
    log = tmp_path / "log.csv"
    np.savetxt(log, np.column_stack([t, q]), delimiter=",", header="t,q0,q1,q2,q3,q4", comments="")
    args = ["run", str(ALPHA / "alpha5.urdf"), "--hydro", str(ALPHA / "alpha5_bluerov2.hydro.toml"), "--joint-log"]
    assert main(args + [str(log), "--out", str(tmp_path / "out")]) == 0
    rows = np.loadtxt(tmp_path / "out" / "vehicle_response.csv", delimiter=",", skiprows=1)
    assert rows.shape == (round(0.5 / REPLAY_STEP) + 1, len(IMU_COLUMNS)) and np.all(np.isfinite(rows))
    assert np.abs(rows[:, IMU_COLUMNS.index("gyro_z")]).max() > 1e-4      # the waist's reaction turns the vehicle
    bad = tmp_path / "bad.csv"
    bad.write_text("t,a,b\n0,1,2\n")
    assert main(args + [str(bad), "--out", str(tmp_path / "bad_out")]) == 2
    assert not (tmp_path / "bad_out").exists()


def test_missing_vehicle_field_is_named(tmp_path):
    text = EXAMPLE.read_text().replace("added_mass = [99.4, 111.3, 291.9, 18.5, 13.2, 21.7]", "", 1)
    with pytest.raises(ArmFileError, match="missing field 'vehicle.added_mass'"):
        _load_text(tmp_path, text)
