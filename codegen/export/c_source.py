"""CasADi's own C code generator, kept as the reference the emitters are checked against (and as
the "before" of the static-analysis comparison); the product's C comes from ``c_emitter``."""
from __future__ import annotations

import tempfile
from pathlib import Path

import casadi as ca


def casadi_reference(functions: list[ca.Function], stem: str, real: str = "double") -> dict[str, str]:
    """CasADi's C for the functions, as it writes it: {stem.c: source, stem.h: declarations}."""
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{stem}.c", {"with_header": True, "casadi_real": real})
        for f in functions:
            cg.add(f)
        cg.generate(str(Path(tmp)) + "/")
        return {name: (Path(tmp) / name).read_text() for name in (f"{stem}.c", f"{stem}.h")}
