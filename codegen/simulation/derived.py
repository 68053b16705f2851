"""Controller settings for the reference a command runs: the rules of ``model.settings_rules``
applied along it (the trajectory file, or the paper's path; a static fallback where neither can be
made), and the joint limits checked on it."""
from __future__ import annotations

from ..description.settings import DERIVED_KEYS, Setup
from ..model.settings_rules import derive
from .trajectory import TrajectoryError, reference


def check_limits(setup: Setup, ref, where: str) -> None:
    """Refuse a reference that leaves a joint's position or speed limits (TrajectoryError naming the
    joint, the time and the value)."""
    for i, lim in enumerate(setup.limits):
        for values, lo, hi, what in ((ref.q[:, i], lim.lower, lim.upper, "position"),
                                     (ref.qd[:, i], -lim.velocity, lim.velocity, "speed")):
            out = (values < lo) | (values > hi)
            if out.any():
                k = int(out.argmax())
                raise TrajectoryError(f"{where}: joint {i} leaves its {what} limits [{lo:g}, {hi:g}] at t = "
                                      f"{ref.t[k]:g} s ({values[k]:.6g}): keep the waypoints inside the limits or "
                                      "slow the trajectory down")


def derive_for(setup: Setup, trajectory=None, limits: bool = False) -> Setup:
    """``derive`` along the reference the commands will run (the trajectory file, or the paper's
    path); where none can be made (e.g. ``generate`` for an arm that is not 3-joint), the static
    fallback of ``disturbance``. ``limits``: refuse a reference outside the joint limits."""
    derive_any = not all(k in setup.controller.given for k in DERIVED_KEYS)
    if not derive_any and not (limits and setup.limits):
        return setup
    try:
        ref = reference(setup, trajectory)
    except TrajectoryError:
        if trajectory is not None or limits:
            raise
        ref = None
    if limits and setup.limits:
        check_limits(setup, ref, str(trajectory or "the paper's path"))
    return derive(setup, ref)[0] if derive_any else setup
