"""A new arm with settings derived from it (issue 18): example-robot-data's UR10 in water, a short
sidecar and a 3-waypoint joint trajectory inside its limits."""
import importlib.metadata

import pytest

from codegen.description.load import load_setup
from codegen.simulation.derived import derive_for
from codegen.simulation.closed_loop import RUNS, LoopFunctions, simulate
from codegen.simulation.compare import error_stats
from codegen.simulation.trajectory import reference

SIDECAR = 'name = "ur10"\n[fluid]\nmedium = "water"\n'
TRAJECTORY = """kind = "joint"
waypoints = [[0.0, 0.0, -1.2, 1.0, 0.0, 0.0, 0.0],
             [0.6, 0.4, -0.9, 0.7, 0.3, 0.2, 0.1],
             [1.2, 0.8, -1.1, 1.1, 0.5, 0.4, 0.2]]
"""


def ur10(tmp_path):
    pytest.importorskip("yourdfpy")          # the URDF arms' tests; the built-in arm's need nothing
    files = [f for f in importlib.metadata.files("example-robot-data") or [] if str(f).endswith("ur10_robot.urdf")]
    if not files:
        pytest.skip("example-robot-data does not ship the UR10")
    (tmp_path / "hydro.toml").write_text(SIDECAR)
    (tmp_path / "move.toml").write_text(TRAJECTORY)
    return load_setup(files[0].locate(), tmp_path / "hydro.toml"), tmp_path / "move.toml"


def assert_observers_help_the_extended_law(label: str, setup, move) -> None:
    """With the derived settings, extended SACD + observers is not worse (max mm) than SACD alone."""
    assert setup.derived_controller, "the sidecar gives no [controller]: every setting is derived"
    ref = reference(setup, move)
    fns = LoopFunctions.of(setup)
    by_name = {r.name: r for r in RUNS}
    sacd, extended = (error_stats(simulate(setup, ref, by_name[name], fns), setup.scenario.settle)["max_mm"]
                      for name in ("sacd", "extended_observer"))
    assert extended <= sacd, (f"{label}, derived settings {setup.derived_controller}: extended SACD + observers "
                              f"{extended:.3f} mm max is worse than SACD alone {sacd:.3f} mm by {extended - sacd:.3f} mm")


def test_derived_settings_make_the_observers_help_the_extended_law_on_the_ur10(tmp_path):
    setup, move = ur10(tmp_path)
    assert_observers_help_the_extended_law("UR10", derive_for(setup, move), move)


def test_derived_settings_make_the_observers_help_the_extended_law_on_the_panda():
    """A second arm with another inertia ratio (rho 11 against the UR10's 27 and the PUMA's 4.3): the
    committed example sidecar and trajectory."""
    from tools import REPO
    pytest.importorskip("yourdfpy")
    files = [f for f in importlib.metadata.files("example-robot-data") or []
             if str(f).endswith("panda_description/urdf/panda.urdf")]
    if not files:
        pytest.skip("example-robot-data does not ship the Panda")
    move = REPO / "examples" / "trajectories" / "panda_move.toml"
    setup = load_setup(files[0].locate(), REPO / "examples" / "urdf" / "panda.hydro.toml")
    assert_observers_help_the_extended_law("Panda", derive_for(setup, move, limits=True), move)


def test_the_built_in_arm_gives_every_setting_and_derives_none():
    from codegen.description.load import default_setup
    setup = default_setup()
    assert derive_for(setup) is setup, "puma3.toml gives every [controller] value: nothing may be derived"


def test_urdf_limits_are_read_and_a_trajectory_outside_them_is_refused_by_joint_time_and_value(tmp_path, capsys):
    from codegen.commands.cli import main
    setup, _ = ur10(tmp_path)
    assert setup.limits[2].upper == pytest.approx(3.14159265359) and setup.limits[0].velocity == 2.16, setup.limits
    (tmp_path / "fast.toml").write_text('kind = "joint"\nwaypoints = [[0.0, 0, 0, 0, 0, 0, 0], '
                                        '[0.5, 4.5, 0, 0, 0, 0, 0]]\n')
    out = tmp_path / "out"
    rc = main(["run", setup.arm.source, "--hydro", str(tmp_path / "hydro.toml"), "--trajectory",
               str(tmp_path / "fast.toml"), "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and "joint 0 leaves its speed limits" in err and "t = " in err, err
    assert not out.exists(), "nothing may be written when the trajectory is refused"


@pytest.mark.parametrize("limit,fragment", [("{lower = 1.0, upper = -1.0}", "link[0].limit.lower"),
                                            ("{velocity = -2.0}", "link[0].limit.velocity"),
                                            ("{speed = 2.0}", "unknown field 'link[0].limit.speed'")])
def test_limits_out_of_order_or_unknown_are_refused_by_field(limit, fragment, tmp_path, capsys):
    from codegen.commands.cli import main
    from codegen.paths import DEFAULT_ARM
    text = DEFAULT_ARM.read_text().replace('joint = "revolute"\nd = 0.67183', f'joint = "revolute"\nlimit = {limit}\n'
                                           'd = 0.67183', 1)
    assert "limit = " in text
    arm = tmp_path / "arm.toml"
    arm.write_text(text)
    out = tmp_path / "gen"
    assert main(["generate", str(arm), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert fragment in err, err
    assert not out.exists()


def test_limits_appear_in_the_header_only_when_given(tmp_path):
    from codegen.description.reader import setup_from_dict
    from codegen.export.catalog import all_exports
    from codegen.export.render import render
    import tomllib
    from codegen.paths import DEFAULT_ARM
    data = tomllib.loads(DEFAULT_ARM.read_text())
    plain = render(setup_from_dict(data), all_exports(setup_from_dict(data)))["puma3.h"]
    data["link"][1]["limit"] = {"lower": -2.0, "upper": 2.0, "velocity": 3.0}
    limited = setup_from_dict(data)
    header = render(limited, all_exports(limited))["puma3.h"]
    assert "PUMA3_Q_LOWER" not in plain
    assert "#define PUMA3_Q_LOWER { -HUGE_VAL, -2.0, -HUGE_VAL }" in header
    assert "#define PUMA3_QD_LIMIT { HUGE_VAL, 3.0, HUGE_VAL }" in header


PUMA_CONTROLLER = "[controller]\ng_star = 7000.0\nk_obs = 10.0\ntau_filter = 5e-3\nk_p = 10.0\nk_i = 0.01\nk_d = 0.4\n"
WARNED_SHARE = 0.1     # the UR10 with the PUMA's g* sits at the observer bound in about half of the periods


def test_the_puma_settings_on_the_ur10_warn_of_the_observer_bound(tmp_path):
    from codegen.simulation.closed_loop import warning_counts
    setup, move = ur10(tmp_path)
    (tmp_path / "hydro.toml").write_text(SIDECAR + PUMA_CONTROLLER)
    from codegen.description.load import load_setup as load
    puma = derive_for(load(setup.arm.source, tmp_path / "hydro.toml"), move)
    assert not puma.derived_controller and puma.controller.g_star == 7000.0
    ref = reference(puma, move)
    run = {r.name: r for r in RUNS}["extended_observer"]
    counts = warning_counts(puma, simulate(puma, ref, run), run, 0.0)
    assert counts["observer_bound"]["share"] > WARNED_SHARE, counts
    assert counts["outside_limits"]["periods"] == 0 and counts["voltage_clamped"]["periods"] == 0, counts


def test_fault_bounds_scale_with_the_arms_own_nominal_run_and_keep_the_built_in_arms():
    from codegen.simulation.faults import FAULT_CASES, NOMINAL_MM, bound_for
    for case in FAULT_CASES:
        assert bound_for(case, NOMINAL_MM) == case.bound_mm, f"{case.name}: the built-in arm's bound moved"
        assert bound_for(case, 0.5 * NOMINAL_MM) == case.bound_mm, f"{case.name}: never below the stated bound"
        assert bound_for(case, 10 * NOMINAL_MM) == pytest.approx(10 * case.bound_mm, rel=1e-3), case.name
