"""The harness scenario's fields: the one table of ``scenario_t`` (c_harness/scenario.h).

Each row is a field of the C struct in its order, the scenario file's key that sets it, its C
type and count, its unit, the bounds the harness accepts (inclusive) and what it means. From this
table come the ctypes struct of libuwh (``ctypes_struct``) and the campaign's sweepable bounds
(``campaign.spec.PARAMETERS``); the C side (struct and the ``KEYS[]`` table of c_harness/scenario.c)
is checked against it field by field - key, offset, size, count, bounds, kind - by ``check_c_keys``, at
every libuwh load and in tests/test_scenario_fields.py on a compiled copy of the C sources.
"""
from __future__ import annotations

import ctypes
from dataclasses import dataclass

# kinds, as the enum of c_harness/scenario.c numbers them
TEXT, REAL, WHOLE, INT = 0, 1, 2, 3
CTYPES = {"double": ctypes.c_double, "int": ctypes.c_int, "char": ctypes.c_char}
SHA256_TEXT = 65          # 64 hex digits and the terminating NUL
MAX_SEED = 2.0 ** 53      # the seed is held in a double: integers up to 2^53 are exact
COEFFICIENT_HI = 1e12     # bound of every runtime parameter (p, plant_p)


@dataclass(frozen=True)
class Field:
    name: str          # of the C struct member
    key: str           # in the scenario file
    ctype: str         # double, int or char
    count: str         # "1", "3", "3n" (n joints), "p" / "plant_p" (runtime vectors), "65" (text)
    unit: str
    lo: float
    hi: float
    kind: int
    required: bool
    doc: str
    sweep: bool = False   # a campaign may draw it

    def numel(self, n: int, p_size: int = 0, plant_p_size: int = 0) -> int:
        """Elements the key reads (0 for a runtime vector the model does not have)."""
        sizes = {"3n": 3 * n, "p": p_size, "plant_p": plant_p_size}
        return sizes[self.count] if self.count in sizes else int(self.count)

    def c_numel(self, n: int, p_size: int = 0, plant_p_size: int = 0) -> int:
        """Elements of the C member: a runtime vector keeps one element when empty (C99)."""
        return max(self.numel(n, p_size, plant_p_size), 1)


def _f(name, ctype, count, unit, lo, hi, kind, required, doc, key=None, sweep=False):
    return Field(name, key or name, ctype, count, unit, float(lo), float(hi), kind, required, doc, sweep)


FIELDS = (
    _f("control_period", "double", "1", "s", 1e-9, 1.0, REAL, True, "control period"),
    _f("plant_substeps", "int", "1", "-", 1, 1000, INT, True, "plant integrator steps per control period"),
    _f("friction_step_time", "double", "1", "s", 0, 1e9, REAL, True, "time of the first friction step",
       sweep=True),
    _f("friction_step_scale", "double", "1", "-", 0, 1e3, REAL, True,
       "k_v and M_fr multiplied at friction_step_time", sweep=True),
    _f("mode", "double", "3", "-", 0, 1, REAL, True, "sacd, observer, extended flags"),
    _f("x0", "double", "3n", "q, qd, I units", -1e9, 1e9, REAL, True, "initial plant state q, qd, I",
       key="initial_state"),
    _f("arm_sha256", "char", str(SHA256_TEXT), "-", 0, 0, TEXT, True, "of the arm file the run is for"),
    _f("seed", "double", "1", "-", 1, MAX_SEED, WHOLE, False, "fault PRNG seed"),
    _f("noise_x2", "double", "1", "rad/s", 0, 1e6, REAL, False, "sigma of white noise on the measured motor speed",
       sweep=True),
    _f("noise_current", "double", "1", "A", 0, 1e6, REAL, False, "sigma of white noise on the measured current",
       sweep=True),
    _f("encoder_counts", "double", "1", "counts/rev", 0, 1e12, WHOLE, False, "encoder resolution of q (0: ideal)",
       sweep=True),
    _f("payload_mass", "double", "1", "kg", 0, 1e6, REAL, False, "unknown point mass grasped at the gripper",
       sweep=True),
    _f("payload_time", "double", "1", "s", 0, 1e9, REAL, False, "when the payload is grasped", sweep=True),
    _f("friction_step2_time", "double", "1", "s", 0, 1e9, REAL, False, "time of the further step (0: none)",
       sweep=True),
    _f("friction_step2_scale", "double", "1", "-", 0, 1e3, REAL, False, "a further friction step's factor",
       sweep=True),
    _f("voltage_limit", "double", "1", "V", 0, 1e9, REAL, False, "amplifier input limit (0: the arm file's)",
       sweep=True),
    _f("stuck_start", "double", "1", "s", 0, 1e9, REAL, False, "measurements frozen from here", sweep=True),
    _f("stuck_periods", "double", "1", "periods", 0, 1e12, WHOLE, False,
       "for this many control periods (0: never)", sweep=True),
    _f("jitter", "double", "1", "periods", 0, 1, REAL, False, "command delay U(0, jitter) control periods",
       sweep=True),
    _f("log_every", "double", "1", "periods", 1, 1e12, WHOLE, False, "write every k-th period to the output"),
    _f("p_star_table", "double", "1", "-", 0, 1, WHOLE, False,
       "1: P* of every reference row from a table made before the loop, controller_law each period"),
    _f("jitter_mean", "double", "1", "-", 0, 1, WHOLE, False,
       "1: a late command integrated as one plant step with the period's mean voltage (jitter_step = mean)"),
    _f("p", "double", "p", "-", 0, COEFFICIENT_HI, REAL, False, "the controller's runtime parameters"),
    _f("plant_p", "double", "plant_p", "-", 0, COEFFICIENT_HI, REAL, False, "the plant's true coefficients"),
)
BY_NAME = {f.name: f for f in FIELDS}


def ctypes_struct(n: int, p_size: int = 0, plant_p_size: int = 0) -> type:
    """``scenario_t`` of a model with n joints and runtime vectors of these sizes, as ctypes."""
    members = []
    for f in FIELDS:
        count = f.c_numel(n, p_size, plant_p_size)
        members.append((f.name, CTYPES[f.ctype] * count if f.count != "1" else CTYPES[f.ctype]))
    return type("Scenario", (ctypes.Structure,), {"_fields_": members})


@dataclass(frozen=True)
class CKey:
    """One row of the C key table, as the harness reports it (scenario_key_info)."""
    key: str
    offset: int      # B, in scenario_t
    size: int        # B, of the field
    count: int
    lo: float
    hi: float
    kind: int
    required: bool


class ScenarioLayoutError(RuntimeError):
    """The C scenario struct or key table does not match FIELDS."""


def check_c_keys(keys: list[CKey], struct_size: int, n: int, p_size: int = 0, plant_p_size: int = 0) -> None:
    """Raise ScenarioLayoutError naming every field where the C table (key, offset, count, bounds,
    kind, required) or the struct's size differs from FIELDS laid out as ctypes does."""
    struct = ctypes_struct(n, p_size, plant_p_size)
    expected = {f.key: f for f in FIELDS if f.numel(n, p_size, plant_p_size) > 0 or f.kind == TEXT}
    got = {k.key: k for k in keys if k.key != "format"}     # format: a key with no field
    problems = [f"key {name!r}: missing in the C table" for name in expected if name not in got]
    problems += [f"key {name!r}: in the C table but not in scenario_fields.FIELDS" for name in got
                 if name not in expected]
    for name in (k for k in expected if k in got):
        f, c = expected[name], got[name]
        member = getattr(struct, f.name)
        want = CKey(name, member.offset, member.size, 0 if f.kind == TEXT else f.numel(n, p_size, plant_p_size),
                    f.lo if f.kind != TEXT else 0.0, f.hi if f.kind != TEXT else 0.0, f.kind, f.required)
        for attr in ("offset", "size", "count", "lo", "hi", "kind", "required"):
            if getattr(c, attr) != getattr(want, attr):
                problems.append(f"key {name!r} (field {f.name}): {attr} is {getattr(c, attr)!r} in C, "
                                f"{getattr(want, attr)!r} in scenario_fields.FIELDS")
    if struct_size != ctypes.sizeof(struct):
        problems.append(f"sizeof(scenario_t) is {struct_size} B in C, {ctypes.sizeof(struct)} B from FIELDS")
    if problems:
        raise ScenarioLayoutError("the harness's scenario_t does not match codegen/simulation/scenario_fields.py: "
                                  + "; ".join(problems))
