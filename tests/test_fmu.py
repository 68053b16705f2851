"""FMU export (--target fmu): FMPy validates both FMUs (FMI 2.0 and 3.0, the default arm and the
UR5 URDF arm), the two connected in an FMPy master over the paper's scenario reproduce the C harness
bit for bit, a step of several periods sub-steps, a step that is not a multiple is refused with a
logged message, the controller's state can be got and set, and `fmpy compile` rebuilds a working
binary from the shipped sources."""
import importlib.metadata
import subprocess
import sys
import zipfile
from dataclasses import replace

import numpy as np
import pytest

from codegen.commands.cli import load, main
from codegen.export.catalog import all_exports
from codegen.export.fmu import fmus, fmus_of_versions
from codegen.description.parameters import controller_vector, entries, plant_entries
from codegen.description.reader import setup_from_dict
from codegen.simulation.closed_loop import RUNS, initial_plant_state, simulate
from codegen.simulation.cosim import Slave, against_harness, cosimulate
from codegen.simulation.trajectory import reference

from arms import default_dict

VERSIONS = (2, 3)
UR5 = "ur_description/urdf/ur5_robot.urdf"
COMPILED_PERIODS = 5000      # periods co-simulated with a binary rebuilt by `fmpy compile`
PARAMETER_PERIODS = 5000     # periods co-simulated with runtime parameters off their defaults
K_V_FACTOR = 1.5             # the plant's true k_v against the controller's
STATE_PERIODS = 200          # controller periods before and after a saved state


def generated(setup, folder):
    """Both FMI versions of an arm's FMUs from one set of exports: version -> (plant, controller)."""
    built = fmus_of_versions(setup, all_exports(setup), {v: folder / f"fmi{v}" for v in VERSIONS})
    return {v: tuple(paths) for v, paths in built.items()}


@pytest.fixture(scope="module")
def fmpy():
    """FMPy (the fmu extra: generating an FMU needs it too); the two tests of what happens without
    the fmu target or FMPy need none."""
    return pytest.importorskip("fmpy")


def validate_fmu(path) -> list:
    from fmpy.validation import validate_fmu as validate
    return validate(path)


@pytest.fixture(scope="module")
def puma(tmp_path_factory, fmpy):
    setup = load(None)
    return setup, generated(setup, tmp_path_factory.mktemp("puma_fmu"))


@pytest.fixture(scope="module")
def paper(puma):
    """The paper's reference and the plant's start state (at rest on its first point, held)."""
    setup = puma[0]
    ref = reference(setup)
    return ref, initial_plant_state(setup, ref)


def ur5_urdf():
    found = [f for f in importlib.metadata.files("example-robot-data") or [] if str(f).endswith(UR5)]
    if not found:
        pytest.skip(f"example-robot-data does not ship {UR5}")
    return found[0].locate()


def variables(fmu, causality):
    import fmpy
    return [v.name for v in fmpy.read_model_description(str(fmu)).modelVariables if v.causality == causality]


@pytest.mark.parametrize("fmi", VERSIONS)
def test_default_arm_fmus_validate_and_name_the_header_ports(puma, fmi, fmpy):
    plant, controller = puma[1][fmi]
    for fmu in (plant, controller):
        assert validate_fmu(str(fmu)) == [], f"{fmu.name} (FMI {fmi}): FMPy reports problems"
    joints = lambda *names: [f"{p}[{i}]" for p in names for i in range(3)]   # noqa: E731
    assert variables(plant, "input") == joints("u") + ["payload"]
    assert variables(plant, "output") == joints("q", "x2", "I") + ["p[0]", "p[1]", "p[2]"]
    assert variables(controller, "input") == joints("q", "x2", "I", "q_d", "qd_d", "qdd_d")
    assert variables(controller, "output") == joints("u", "P_star", "P_hat")
    units = {v.name: v.unit for v in fmpy.read_model_description(str(plant)).modelVariables}
    assert (units["u[0]"], units["q[0]"], units["x2[0]"], units["I[0]"], units["p[0]"]) == ("V", "rad", "rad/s", "A", "m")


def test_urdf_arm_fmus_validate(fmpy, tmp_path):
    hydro = tmp_path / "hydro.toml"
    hydro.write_text("")
    setup = load(str(ur5_urdf()), str(hydro))
    for fmi, units in generated(setup, tmp_path).items():
        for fmu in units:
            assert validate_fmu(str(fmu)) == [], f"{fmu.name} (FMI {fmi}): FMPy reports problems"
        assert variables(units[0], "input")[:6] == [f"u[{i}]" for i in range(6)]


def test_connected_fmus_reproduce_the_c_harness_bit_for_bit(puma, tmp_path):
    setup, units = puma
    results = against_harness(setup, tmp_path, units, RUNS)
    for version, runs in results.items():
        for run, r in runs.items():
            assert r["bit_identical"], (f"{version} {run}: FMUs differ from the C harness: joint angles by up to "
                                        f"{r['max_q_diff_rad']:.3g} rad, gripper error by {r['max_err_diff_mm']:.3g} mm")


@pytest.mark.parametrize("fmi", VERSIONS)
def test_a_step_of_several_periods_substeps_and_a_fraction_is_refused(puma, fmi, capfd):
    setup, units = puma
    ts, periods = setup.controller.control_period, 10
    outs = []
    for h, count in ((ts, periods), (periods * ts, 1)):
        plant = Slave(units[fmi][0], "plant")
        plant.start({"u[0]": 2.0, "u[1]": -1.0}, 0.0)
        for k in range(count):
            plant.step(k * h, h)
        outs.append(plant.get(plant.refs(["q[0]", "q[1]", "x2[2]", "I[1]", "p[2]"])))
        if count == 1:
            with pytest.raises(Exception):
                plant.step(h, 1.5 * ts)
        plant.close()
    assert outs[0] == outs[1], f"FMI {fmi}: one step of {periods} periods != {periods} steps: {outs}"
    assert "not a whole number of control periods" in capfd.readouterr().out


@pytest.mark.parametrize("fmi", VERSIONS)
def test_controller_state_get_and_set(puma, paper, fmi):
    setup, units = puma
    ref, ts = paper[0], setup.controller.control_period
    ctrl = Slave(units[fmi][1], "controller")
    ctrl.start({}, 0.0)
    inputs = ctrl.refs([f"{p}[{i}]" for p in ("q", "x2", "I", "q_d", "qd_d", "qdd_d") for i in range(3)])
    u = ctrl.refs([f"u[{i}]" for i in range(3)])

    def period(k):
        ctrl.set(inputs, [*(ref.q[0] * 0.9), *np.full(3, 0.1), *np.full(3, 0.5), *ref.q[k], *ref.qd[k], *ref.qdd[k]])
        ctrl.step(k * ts, ts)
        return ctrl.get(u)
    for k in range(STATE_PERIODS):
        period(k)
    saved = ctrl.fmu.getFMUState()
    first = [period(STATE_PERIODS + k) for k in range(STATE_PERIODS)]
    ctrl.fmu.setFMUState(saved)
    again = [period(STATE_PERIODS + k) for k in range(STATE_PERIODS)]
    (ctrl.fmu.freeFMUstate if fmi == 2 else ctrl.fmu.freeFMUState)(saved)
    ctrl.close()
    assert first == again, f"FMI {fmi}: outputs after restoring the state differ"
    assert first[0] != first[-1], "the controller's state does not change its output (the test would prove nothing)"


def shortened(ref, rows):
    return replace(ref, t=ref.t[:rows], q=ref.q[:rows], qd=ref.qd[:rows], qdd=ref.qdd[:rows], p=ref.p[:rows])


def test_runtime_parameters_are_fmi_parameters_and_reach_the_c(fmpy, tmp_path):
    """The default arm with runtime = ["drive"]: k_v and M_fr of each drive are tunable parameters
    of both FMUs; with the plant's k_v off by K_V_FACTOR the FMU loop equals the Python loop (itself
    bit-identical to the C harness, tests/test_parameters.py) given the same p."""
    d = default_dict()
    d["parameters"] = {"runtime": ["drive"]}
    setup = setup_from_dict(d, "puma3_drive.toml")
    plant, controller = fmus(setup, all_exports(setup), tmp_path, 2)
    names = [e.name for e in entries(setup.arm, setup.controller)]
    assert names == [f"drive[{i}].{f}" for i in range(3) for f in ("k_v", "M_fr")]
    for fmu in (plant, controller):
        assert validate_fmu(str(fmu)) == [], fmu.name
        assert set(names) <= set(variables(fmu, "parameter")), f"{fmu.name}: runtime entries missing"
    plant_p = [v * (K_V_FACTOR if e.field == "k_v" else 1.0) for e, v in
               zip(plant_entries(setup), [e.nominal for e in plant_entries(setup)])]
    ref = shortened(reference(setup), PARAMETER_PERIODS)
    x0 = initial_plant_state(setup, ref, plant_p)
    run = RUNS[-1]
    got = cosimulate(setup, plant, controller, ref, run, x0, dict(zip(names, plant_p)))
    want = simulate(setup, ref, run, p=controller_vector(setup), plant_p=plant_p, x0=x0)
    nominal = simulate(setup, ref, run, x0=x0)
    assert np.array_equal(got, want), f"FMU loop differs from the Python loop by up to {np.abs(got - want).max():.3g}"
    assert not np.array_equal(got, nominal), "the plant's k_v changed nothing (the test would prove nothing)"


def without_binaries(fmu, out):
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            if not item.filename.startswith("binaries/"):
                dst.writestr(item, src.read(item))
    return out


def test_fmpy_compile_rebuilds_working_binaries(puma, paper, tmp_path):
    """The FMI 2 plant and the FMI 3 controller, stripped of their binaries and rebuilt by `fmpy
    compile` (CMake, all warnings as errors), run the loop exactly as the shipped ones."""
    setup, units = puma
    ref, x0 = paper
    short = shortened(ref, COMPILED_PERIODS)
    plant2 = without_binaries(units[2][0], tmp_path / units[2][0].name)
    ctrl3 = without_binaries(units[3][1], tmp_path / units[3][1].name)
    for fmu in (plant2, ctrl3):
        proc = subprocess.run([sys.executable, "-m", "fmpy", "compile", "--all-warnings", "--warning-as-error",
                               str(fmu)], capture_output=True, text=True)
        assert proc.returncode == 0, f"fmpy compile {fmu.name} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
        assert validate_fmu(str(fmu)) == [], fmu.name
    run = RUNS[-1]
    for rebuilt, shipped in (((plant2, units[2][1]), units[2]), ((units[3][0], ctrl3), units[3])):
        got = cosimulate(setup, *rebuilt, short, run, x0)
        want = cosimulate(setup, *shipped, short, run, x0)
        assert np.array_equal(got, want), (f"rebuilt {rebuilt}: differs from the shipped binary by up to "
                                           f"{np.abs(got - want).max():.3g}")


def test_without_fmpy_the_fmu_target_says_how_to_install_it(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "fmpy", None)
    assert main(["generate", "--target", "fmu", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert 'pip install "uwcodegen[fmu]"' in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "out").exists()


def test_fmi_without_the_fmu_target_is_a_usage_error(tmp_path, capsys):
    assert main(["generate", "--fmi", "3", "--out", str(tmp_path / "out")]) == 2
    assert "--fmi goes with --target fmu" in capsys.readouterr().err
