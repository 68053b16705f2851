"""Generated C against in-process CasADi: compile a generated folder into a shared library, load it
back, call every function's flat form (``NAME_fn_eval``) on seeded inputs and compare its outputs
with the CasADi function evaluated on the same inputs (CasADi's own codegen tests do the same:
strict compile, load back, compare).

Double: bit for bit (the same IEEE operations in the same order, at the documented flags: no
``-ffast-math``, no FMA contraction, which ``-std=c99`` keeps off in GCC). Float: within
``FLOAT_ULP_BOUND`` units in the last place of float at the output's scale (CasADi evaluates in
double on the float-rounded inputs; the C rounds every operation to float).
"""
from __future__ import annotations

import ctypes
import math
import os
import shlex
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..tools import MATH_C_FLAGS, SINGLE_C_FLAGS, STRICT_C_FLAGS, run

# float C vs CasADi (double), per output: max |C - CasADi| / ulp_float(max |CasADi|), i.e. in units of the
# last place of float at the output's largest entry. Worst seen on the built-in arm and the Panda (URDF, 7 joints):
# docs/testing.md. Double is bit for bit.
FLOAT_ULP_BOUND = 4096.0
UNLIMITED = 2.0          # rad | m, rad/s | m/s and every other input: +-UNLIMITED where the arm gives no limit
POSITIONS, SPEEDS = ("q", "q_d"), ("qd", "qd_d")     # joint quantities the limits bound
REAL = {"double": ctypes.c_double, "float": ctypes.c_float}
NUMPY_REAL = {"double": np.float64, "float": np.float32}


# check's optimisation level where CFLAGS is not set: the values do not depend on it (x86-64: SSE2
# arithmetic at every level; the emitted C has one operation per statement, so nothing contracts to an
# FMA under -std=c99), only the compile time does: a 7-joint arm's 3 MB simulation file takes 20 s of CPU
# at -O0, 234 s at -O1, 572 s at -O2 (docs/ci.md). The project's own tests compile at -O2.
CHECK_OPT = "-O0"


def default_flags(precision: str) -> list[str]:
    """The project's strict flags (and the single-precision warnings in float), CHECK_OPT and the
    recommended math flag."""
    return [*STRICT_C_FLAGS, *(SINGLE_C_FLAGS if precision == "float" else ()), CHECK_OPT, *MATH_C_FLAGS]


def user_compiler(precision: str) -> tuple[list[str], list[str]]:
    """(compiler command, flags): ``CC`` (default gcc) and ``CFLAGS`` from the environment, the
    project's flags (``default_flags``) where CFLAGS is not set."""
    cc = shlex.split(os.environ.get("CC") or "gcc")
    cflags = os.environ.get("CFLAGS")
    return cc, shlex.split(cflags) if cflags is not None else default_flags(precision)


@dataclass(frozen=True)
class Build:
    """A compiled library and what the compiler said."""
    library: Path | None       # None: the build failed
    command: list[str]         # the command that failed, else the compiler and its flags
    output: str                # the compiler's stderr and stdout (warnings, errors)


# Link flags that make GCC (before 13, x86) add crtfastmath.o to a shared library: loading it sets
# flush-to-zero and denormals-are-zero for the whole process, so every later computation in the
# checker's process (CasADi's reference values included) would flush subnormals. They are kept for
# compiling, where they do what the user asked, and left out of the link.
FTZ_LINK_FLAGS = ("-ffast-math", "-Ofast", "-funsafe-math-optimizations", "-mdaz-ftz")


def compile_library(sources, out: Path, flags, cc=("gcc",)) -> Build:
    """C sources (a generated folder's ``*.c``) into the shared library ``out``: each source to an
    object (``-fPIC``, in parallel, one per core), then linked (``-shared``, without FTZ_LINK_FLAGS)."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    objects = [out.parent / f"{Path(src).stem}.o" for src in sources]
    compiles = [[*cc, *flags, "-fPIC", "-c", str(src), "-o", str(obj)] for src, obj in zip(sources, objects)]
    link = [*cc, *(f for f in flags if f not in FTZ_LINK_FLAGS), "-shared", "-o", str(out), *map(str, objects), "-lm"]
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        procs = list(pool.map(run, compiles))
    if all(p.returncode == 0 for p in procs):
        procs.append(run(link))
    text = "\n".join(t for p in procs for t in (p.stderr.strip(), p.stdout.strip()) if t)
    failed = next((cmd for cmd, p in zip([*compiles, link], procs) if p.returncode != 0), None)
    return Build(None if failed else out, failed or [*cc, *flags], text)


def call_flat(dll, f, args, precision: str = "double") -> list[np.ndarray]:
    """NAME_fn_eval(inputs..., outputs...) through ctypes, as a C caller uses it; outputs as float64."""
    real = REAL[precision]
    c_in = [(real * len(a))(*a) for a in args]
    c_out = [(real * f.numel_out(i))() for i in range(f.n_out())]
    status = getattr(dll, f"{f.name()}_eval")(*c_in, *c_out)
    if status != 0:
        raise RuntimeError(f"{f.name()}_eval returned {status}")
    return [np.array(o[:], dtype=np.float64) for o in c_out]


def casadi_outputs(f, args) -> list[np.ndarray]:
    """f on flat (column-major) inputs, as C sees them; outputs flattened the same way."""
    out = f(*(np.reshape(a, f.size_in(i), order="F") for i, a in enumerate(args)))
    out = out if isinstance(out, (list, tuple)) else [out]
    return [np.array(o).ravel(order="F") for o in out]


def _unit_quaternion(rng) -> np.ndarray:
    v = rng.normal(size=4)
    return v / np.linalg.norm(v)


def _bounded(rng, lower, upper, n) -> np.ndarray:
    lo = np.array([x if math.isfinite(x) else -UNLIMITED for x in lower])[:n]
    hi = np.array([x if math.isfinite(x) else UNLIMITED for x in upper])[:n]
    return rng.uniform(lo, hi)


def seeded_inputs(e, setup, rng) -> list[np.ndarray]:
    """One set of inputs of an export, within the arm's limits: positions (q, q_d and the plant
    state's q) within the joint limits, velocities within the speed limits (+-UNLIMITED where none
    is given), ``mode`` one of the four modes, ``extended`` 0 or 1, ``dt`` up to the control period,
    ``friction_scale`` in [0.5, 2], ``payload`` in [0, 2] kg, quaternions of unit length; any other
    input in +-UNLIMITED."""
    from ..model.drives import MODES
    n, f = setup.arm.n, e.function
    lims = setup.limits or ()
    lower = [lim.lower for lim in lims] or [-math.inf] * n
    upper = [lim.upper for lim in lims] or [math.inf] * n
    speed = [lim.velocity for lim in lims] or [math.inf] * n
    modes = list(MODES.values())
    args = []
    for i in range(f.n_in()):
        name, size = f.name_in(i), f.numel_in(i)
        x = rng.uniform(-UNLIMITED, UNLIMITED, size)
        if name in POSITIONS and size == n:
            x = _bounded(rng, lower, upper, n)
        elif name in SPEEDS and size == n:
            x = _bounded(rng, [-s for s in speed], speed, n)
        elif name == "x" and size >= 2 * n and e.lane_function is None:        # plant state: q, qd, I, ...
            x[:n], x[n:2 * n] = _bounded(rng, lower, upper, n), _bounded(rng, [-s for s in speed], speed, n)
        elif name == "mode":
            x = np.array(modes[rng.integers(len(modes))], dtype=float)
        elif name == "extended":
            x = np.array([float(rng.integers(2))])
        elif name == "dt":
            x = rng.uniform(0.0, setup.controller.control_period, size)
        elif name == "friction_scale":
            x = rng.uniform(0.5, 2.0, size)
        elif name == "payload":
            x = rng.uniform(0.0, 2.0, size)
        for index, offset, values in e.held:
            if index == i:
                x[offset:offset + len(values)] = _unit_quaternion(rng) if len(values) == 4 else values
        args.append(x)
    return args


def ulps(got: np.ndarray, ref: np.ndarray, precision: str, scale: float | None = None) -> float:
    """max |got - ref| in units of the last place of ``precision`` at ``scale`` (default: ref's largest
    |entry|); inf where one is not finite and the other differs (NaN against a number)."""
    if np.array_equal(got, ref, equal_nan=True):
        return 0.0
    if not (np.all(np.isfinite(got)) and np.all(np.isfinite(ref))):
        return math.inf
    if scale is None:
        scale = float(np.abs(ref).max()) if ref.size else 0.0
    unit = float(np.spacing(NUMPY_REAL[precision](scale))) if scale > 0 else float(np.finfo(NUMPY_REAL[precision]).tiny)
    return float(np.abs(got - ref).max()) / unit


@dataclass(frozen=True)
class Mismatch:
    function: str
    output: str
    sample: int              # which seeded input (0-based)
    inputs: dict             # port -> values
    difference: float        # max |C - CasADi| over the output
    ulps: float              # the same in units of the last place (ulps())
    bound: float             # ulps allowed


def backward_error(functions: dict, name: str, args, got, want) -> tuple[np.ndarray, np.ndarray, float]:
    """Forward dynamics by its backward error: the torques M (qdd_C - qdd) against the applied
    tau - h, where M and h are CasADi's. Its forward error is float's rounding amplified by cond(M),
    the solve's conditioning (a posture of a 7-joint arm reaches 1e4), not a fault of the code.
    Returns (M qdd_C - M qdd, zeros, the normwise scale max(|tau - h| + |M| |qdd_C|))."""
    prefix = name.removesuffix("_forward_dynamics")
    q, qd, tau, *rest = args
    m = casadi_outputs(functions[f"{prefix}_mass_matrix"], [q, qd, *rest])[0].reshape(len(q), len(q), order="F")
    h = casadi_outputs(functions[f"{prefix}_bias"], [q, qd, *rest])[0]
    residual = m @ (got - want)
    return residual, np.zeros_like(residual), float((np.abs(tau - h) + np.abs(m) @ np.abs(got)).max())


def compare_function(dll, e, functions: dict, setup, precision: str, samples: int, seed: int
                     ) -> tuple[float, Mismatch | None]:
    """(worst ulps over the samples and outputs, the first mismatch or None) of one export;
    ``functions``: every export's CasADi function by name (float forward dynamics is compared by
    its backward error, with the arm's mass matrix and bias)."""
    f = e.function
    rng = np.random.default_rng(seed)
    bound = 0.0 if precision == "double" else FLOAT_ULP_BOUND
    solve = precision == "float" and f.name().endswith("_forward_dynamics")
    worst = 0.0
    for k in range(samples):
        args = [np.asarray(a, dtype=NUMPY_REAL[precision]).astype(np.float64) for a in seeded_inputs(e, setup, rng)]
        for j, (ref, got) in enumerate(zip(casadi_outputs(f, args), call_flat(dll, f, args, precision))):
            scale = None
            if solve:
                got, ref, scale = backward_error(functions, f.name(), args, got, ref)
            u = ulps(got, ref, precision, scale)
            worst = max(worst, u)
            if not u <= bound:
                inputs = {f.name_in(i): [float(v) for v in a] for i, a in enumerate(args)}
                diff = np.abs(got - ref)
                size = float(diff.max()) if np.all(np.isfinite(diff)) else math.inf
                return worst, Mismatch(f.name(), f.name_out(j) + (" (backward error)" if solve else ""), k, inputs,
                                       size, u, bound)
    return worst, None
