"""Faults of the closed loop (scenario options shared by the C harness and the Python reference).

Both sides draw the same pseudo-random numbers (xorshift64*, Box-Muller with the C library's log,
cos and sqrt) in the same order each period: motor-speed noise per joint, current noise per joint,
then the command delay; a draw happens only for an enabled fault, so a fault-free run is the
plain loop.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

MASK64 = (1 << 64) - 1


@dataclass(frozen=True)
class Faults:
    seed: int = 1                     # PRNG seed (> 0)
    noise_x2: float = 0.0             # rad/s, sigma of white noise on the measured motor speed
    noise_current: float = 0.0        # A, sigma of white noise on the measured current
    encoder_counts: int = 0           # counts per output-shaft revolution of q; 0: ideal
    payload_mass: float = 0.0         # kg, point mass grasped at the gripper at payload_time
    payload_time: float = 0.0         # s
    friction_step2_time: float = 0.0  # s, a further friction step (0: none)
    friction_step2_scale: float = 1.0
    voltage_limit: float = 0.0        # V, amplifier input limit (0: none)
    stuck_start: float = 0.0          # s, measurements frozen from here ...
    stuck_periods: int = 0            # ... for this many control periods (0: never)
    jitter: float = 0.0               # the command arrives late by U(0, jitter) control periods

    def items(self):
        return [(f.name, getattr(self, f.name)) for f in fields(self)]


NONE = Faults()


class Rng:
    """xorshift64* -> uniform (0, 1] and standard normal, bit-identical to c_harness/faults.c."""

    def __init__(self, seed: int):
        self.state = seed & MASK64 or 1

    def uniform(self) -> float:
        x = self.state
        x ^= x >> 12
        x ^= (x << 25) & MASK64
        x ^= x >> 27
        self.state = x
        return (((x * 0x2545F4914F6CDD1D) & MASK64) >> 11) * (1.0 / 9007199254740992.0) + (1.0 / 9007199254740992.0)

    def normal(self) -> float:
        u1 = self.uniform()
        u2 = self.uniform()
        return math.sqrt(-2.0 * math.log(u1)) * math.cos(6.283185307179586 * u2)


def quantize(q: float, counts: int) -> float:
    step = 6.283185307179586 / counts
    return step * math.floor(q / step + 0.5)


# mm, the built-in arm's nominal ("none") max error on the paper's path, the millimetres the bounds below
# are stated for (docs/figures/faults.json); tests/test_faults.py checks that the built-in arm still measures it
NOMINAL_MM = 1.171


@dataclass(frozen=True)
class FaultCase:
    name: str
    faults: Faults
    bound_mm: float          # stated bound: max gripper error after the settle time, extended SACD +
                             # observers (about 1.5 x what was measured when the case was added)
    what: str


FAULT_CASES = (
    FaultCase("none", NONE, 1.5, "no fault (reference)"),
    FaultCase("noise", Faults(noise_x2=0.5, noise_current=0.1), 1.5,
              "white noise, sigma 0.5 rad/s on motor speed and 0.1 A on current"),
    FaultCase("encoder", Faults(encoder_counts=65536), 1.5, "q quantised by a 16-bit encoder (65536 counts/rev)"),
    FaultCase("payload", Faults(payload_mass=2.0, payload_time=1.0), 1.5,
              "2 kg unknown point mass grasped at the gripper at t = 1 s"),
    FaultCase("friction", Faults(friction_step2_time=1.0, friction_step2_scale=1.5), 3.5,
              "a further friction step: k_v and M_fr x 1.5 at t = 1 s (and x 1.2 at 2 s)"),
    FaultCase("saturation", Faults(voltage_limit=0.45), 9.0,
              "amplifier input saturated at 0.45 V (15.75 V at the motor), PID anti-windup"),
    FaultCase("stuck", Faults(stuck_start=1.0, stuck_periods=50), 1.5,
              "all measurements frozen (last value held) for 50 periods (5 ms) from t = 1 s"),
    FaultCase("jitter", Faults(jitter=0.5), 1.5, "each command arrives late by U(0, 0.5) control periods"),
)


def bound_for(case: FaultCase, nominal_mm: float) -> float:
    """The case's bound for an arm whose nominal run's max error is ``nominal_mm``: the stated bound
    scaled by that arm's nominal over the built-in arm's (NOMINAL_MM), never below the stated bound
    (the built-in arm keeps its millimetres; a less precise arm is judged against itself)."""
    return max(case.bound_mm, round(case.bound_mm * nominal_mm / NOMINAL_MM, 3))


def case_bounds(cases, measured_mm: float, stated_mm: float | None) -> dict[str, float | None]:
    """The bound (mm) each case is judged by; None: not judged. ``stated_mm``: the arm's nominal max
    error stated beforehand (NOMINAL_MM on the built-in arm, where the bounds are the stated ones;
    ``faults --nominal-mm`` for another arm): every case, the fault-free one too, is judged against
    bound_for at that nominal, so a regression that makes every error larger fails. Without it the
    bounds scale with the nominal ``measured_mm`` of this very run, and the fault-free case, their
    reference, is not judged (it would always pass)."""
    nominal = measured_mm if stated_mm is None else stated_mm
    return {c.name: None if stated_mm is None and c.faults == NONE else bound_for(c, nominal) for c in cases}
