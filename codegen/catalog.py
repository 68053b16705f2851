"""The exported function set of an arm, with the documentation the header shows."""
from __future__ import annotations

from .arm import Arm
from .dynamics import bias, forward_dynamics, gripper_position, inverse_dynamics, mass_matrix
from .export import Export, Port

Q = Port("q", "rad | m", "joint positions (revolute | prismatic)")
QD = Port("qd", "rad/s | m/s", "joint velocities")
QDD = Port("qdd", "rad/s^2 | m/s^2", "joint accelerations")
VEHICLE = (Port("v0", "m/s", "base (vehicle) linear velocity, frame 0; 0 if fixed"),
           Port("w0", "rad/s", "base angular velocity, frame 0"),
           Port("dw0", "rad/s^2", "base angular acceleration, frame 0"),
           Port("a0", "m/s^2", "base linear acceleration (true, without gravity), frame 0"))
TAU = Port("tau", "N m | N", "joint torques (revolute) | forces (prismatic)")


def model_exports(arm: Arm) -> list[Export]:
    """Inverse dynamics, mass matrix, bias, forward dynamics and gripper position."""
    return [
        Export(inverse_dynamics(arm), "underwater inverse dynamics tau(q, qd, qdd) (recursive Newton-Euler)",
               (Q, QD, QDD, *VEHICLE), (TAU,)),
        Export(mass_matrix(arm), "joint-space mass matrix M = d tau / d qdd, incl. added fluid mass",
               (Q, QD, *VEHICLE), (Port("M", "kg m^2 | kg m | kg", "mass matrix, symmetric"),)),
        Export(bias(arm), "bias h = tau(q, qd, 0): Coriolis, gravity, buoyancy, drag",
               (Q, QD, *VEHICLE), (Port("h", "N m | N", "bias torques / forces"),)),
        Export(forward_dynamics(arm), "forward dynamics qdd = M^-1 (tau - h)",
               (Q, QD, Port("tau", "N m | N", "applied joint torques / forces"), *VEHICLE),
               (Port("qdd", "rad/s^2 | m/s^2", "joint accelerations"),)),
        Export(gripper_position(arm), "gripper point position (forward kinematics)",
               (Q,), (Port("p", "m", "gripper point in the base frame"),)),
    ]


def all_exports(arm: Arm) -> list[Export]:
    """Everything generated for an arm."""
    return model_exports(arm)
