"""Loading an arm: an arm file (TOML, ``reader``) or a URDF with its hydrodynamics sidecar (``urdf``)."""
from __future__ import annotations

from pathlib import Path

from ..paths import DEFAULT_ARM
from .model import Arm
from .reader import read_arm_file
from .schema import ArmFileError
from .settings import Setup
from .urdf import load_urdf


def load_setup(path, hydro=None) -> Setup:
    """Load and validate an arm file, or a URDF (``*.urdf``) with its hydrodynamics sidecar
    ``hydro``: the arm and the settings next to it. Errors name the file, the field and the fix."""
    path = Path(path)
    if path.suffix.lower() == ".urdf":
        return load_urdf(path, hydro)
    if hydro is not None:
        raise ArmFileError(f"{hydro}: a hydrodynamics sidecar goes with a URDF, not with the arm file {path}")
    return read_arm_file(path)


def load_arm(path, hydro=None) -> Arm:
    """Load and validate an arm file (or a URDF with its sidecar); raises ArmFileError naming file,
    field and fix."""
    return load_setup(path, hydro).arm


def default_setup() -> Setup:
    """The built-in 3-DOF PUMA-type arm of the paper's section 6, with its settings."""
    return load_setup(DEFAULT_ARM)


def default_arm() -> Arm:
    """The built-in 3-DOF PUMA-type arm of the paper's section 6."""
    return default_setup().arm
