"""The arms the build and throughput benchmarks run: the built-in PUMA on the paper's path, PR2's
right arm (7 joints, example-robot-data, examples/urdf/pr2_right_arm.hydro.toml) and the UR10 (6,
examples/urdf/ur10.hydro.toml), each along its example trajectory, settings derived as the CLI does."""
from __future__ import annotations

import importlib.metadata
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
URDF = {"pr2": ("pr2_description/urdf/pr2.urdf", "pr2_right_arm"), "ur10": ("ur_description/urdf/ur10_robot.urdf", "ur10")}
ARMS = ("default", *URDF)


def urdf_path(arm: str) -> Path:
    rel = URDF[arm][0]
    found = [f for f in importlib.metadata.files("example-robot-data") or [] if str(f).endswith(rel)]
    if not found:
        raise SystemExit(f"example-robot-data does not ship {rel}: pip install example-robot-data")
    return Path(found[0].locate())


def arm_args(arm: str) -> list[str]:
    """The command-line arguments that select the arm (empty for the built-in one)."""
    if arm == "default":
        return []
    stem = URDF[arm][1]
    move = "ur10_move" if arm == "ur10" else f"{stem}_move"
    return [str(urdf_path(arm)), "--hydro", str(ROOT / "examples" / "urdf" / f"{stem}.hydro.toml"),
            "--trajectory", str(ROOT / "examples" / "trajectories" / f"{move}.toml")]


def setup_of(arm: str):
    """(setup with derived settings, trajectory file or None), as the commands load them."""
    from codegen.description.load import default_setup, load_setup
    from codegen.simulation.derived import derive_for
    if arm == "default":
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return derive_for(default_setup(), None, True), None
    args = arm_args(arm)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        setup = load_setup(Path(args[0]), Path(args[2]))
    return derive_for(setup, args[4], True), args[4]
