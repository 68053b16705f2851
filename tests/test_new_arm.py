"""A new arm with settings derived from it (issue 18): example-robot-data's UR10 in water, a short
sidecar and a 3-waypoint joint trajectory inside its limits."""
import importlib.metadata

import pytest

from codegen.description.load import load_setup
from codegen.model.settings_rules import derive_for
from codegen.simulation.closed_loop import RUNS, LoopFunctions, simulate
from codegen.simulation.compare import error_stats
from codegen.simulation.trajectory import reference

pytest.importorskip("yourdfpy")

SIDECAR = 'name = "ur10"\n[fluid]\nmedium = "water"\n'
TRAJECTORY = """kind = "joint"
waypoints = [[0.0, 0.0, -1.2, 1.0, 0.0, 0.0, 0.0],
             [0.6, 0.4, -0.9, 0.7, 0.3, 0.2, 0.1],
             [1.2, 0.8, -1.1, 1.1, 0.5, 0.4, 0.2]]
"""


def ur10(tmp_path):
    files = [f for f in importlib.metadata.files("example-robot-data") or [] if str(f).endswith("ur10_robot.urdf")]
    if not files:
        pytest.skip("example-robot-data does not ship the UR10")
    (tmp_path / "hydro.toml").write_text(SIDECAR)
    (tmp_path / "move.toml").write_text(TRAJECTORY)
    return load_setup(files[0].locate(), tmp_path / "hydro.toml"), tmp_path / "move.toml"


def test_derived_settings_make_the_observers_help_the_extended_law_on_the_ur10(tmp_path):
    setup, move = ur10(tmp_path)
    setup = derive_for(setup, move)
    assert setup.derived_controller, "the sidecar gives no [controller]: every setting is derived"
    ref = reference(setup, move)
    fns = LoopFunctions.of(setup)
    by_name = {r.name: r for r in RUNS}
    sacd, extended = (error_stats(simulate(setup, ref, by_name[name], fns), setup.scenario.settle)["max_mm"]
                      for name in ("sacd", "extended_observer"))
    assert extended <= sacd, (f"UR10, derived settings {setup.derived_controller}: extended SACD + observers "
                              f"{extended:.3f} mm max is worse than SACD alone {sacd:.3f} mm by {extended - sacd:.3f} mm")


def test_the_built_in_arm_gives_every_setting_and_derives_none():
    from codegen.description.load import default_setup
    setup = default_setup()
    assert derive_for(setup) is setup, "puma3.toml gives every [controller] value: nothing may be derived"
