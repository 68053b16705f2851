"""Code generator for the controller of an underwater manipulator.

Pipeline: arm description (``arm``) -> symbolic model (``rnea``, ``fluid``, ``dynamics``,
``drives``) -> export (``export``) -> C (``generated/``) -> harness (``c_harness/``).
"""
from .arm import Arm, ArmFileError, default_arm, load_arm, without_fluid
from .dynamics import bias, forward_dynamics, gripper_position, inverse_dynamics, mass_matrix

__version__ = "0.1.0"
__all__ = ["Arm", "ArmFileError", "default_arm", "load_arm", "without_fluid", "inverse_dynamics",
           "mass_matrix", "bias", "forward_dynamics", "gripper_position", "__version__"]
