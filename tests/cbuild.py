"""Compile generated C under the strict flag set, for loading back into the tests: the package's own
way (codegen.export.verify, which ``check`` uses too), with a warning-free build asserted."""
from pathlib import Path

import numpy as np

from codegen.export.verify import call_flat, casadi_outputs, compile_library  # noqa: F401  (the tests' helpers)
from codegen.tools import STRICT_C_FLAGS


def compile_shared(src_dir: Path, out: Path, extra=()) -> Path:
    build = compile_library(sorted(Path(src_dir).glob("*.c")), out, [*STRICT_C_FLAGS, *extra, "-O2"])
    assert build.library is not None and not build.output, f"{' '.join(build.command)}\n{build.output}"
    return out


def random_inputs(f, rng, zero_velocity):
    args = []
    for i in range(f.n_in()):
        x = rng.uniform(-2, 2, f.numel_in(i))
        if zero_velocity and f.name_in(i) in ("qd", "v0", "w0", "dw0", "a0"):
            x = np.zeros(f.numel_in(i))
        args.append(x)
    return args
