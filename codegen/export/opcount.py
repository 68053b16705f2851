"""Operation counts of an SX function by kind, from CasADi's instruction list."""
from __future__ import annotations

from collections import Counter

import casadi as ca

from .ir import OPERATIONS

KIND_ORDER = ("add", "mul", "div", "sqrt", "log", "trig", "compare")
KINDS = {kind: tuple(op for op, (_, _, k) in OPERATIONS.items() if k == kind) for kind in KIND_ORDER}
UNCOUNTED = (ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST, ca.OP_PARAMETER)
_KIND_OF = {op: kind for kind, ops in KINDS.items() for op in ops}


def op_counts(f: ca.Function) -> dict[str, int]:
    """Arithmetic operations by kind (inputs, outputs and constants not counted); a call to another
    function (the plant's ODE, once per stage) counts that function's operations."""
    counts = Counter({k: 0 for k in KINDS})
    sx = None
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        if op in UNCOUNTED:
            continue
        if op == ca.OP_CALL:
            sx = f.instructions_sx() if sx is None else sx
            inner = op_counts(ca.SX(sx[k]).which_function())
            counts.update({kind: n for kind, n in inner.items() if kind != "total"})
            continue
        counts[_KIND_OF.get(op, "other")] += 1
    counts["total"] = sum(v for k, v in counts.items() if k != "total")
    return dict(counts)
