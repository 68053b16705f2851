"""The intermediate form every emitter reads: a CasADi function as a flat list of operations.

An SX function's algorithm (``Function.instruction_*``) is already a straight-line program over a
work vector whose slots CasADi reuses: each instruction reads slots and writes one. ``Kernel``
keeps exactly that — the same operations in the same order, so that every emitter reproduces
CasADi's values bit for bit — plus the dense shape of every port. Structurally zero output
entries (a sparse mass matrix, say) become explicit zeros: every port is dense.
An SX function may call another SX function that was made with ``never_inline`` (CasADi's call
node: the plant's ODE, evaluated once per Runge-Kutta stage): the op ``call`` reads the callee's
input elements from locals and writes its output elements to locals (-1: not used), and the
kernel lists its callees (``Kernel.callees``), each once, callees of callees first.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

# CasADi opcode -> (IR name, operands, cost kind): the one table of operations. The emitters implement
# every row with an IR name; a row without one (None) is only counted by kind (opcount) and refused by
# the emitters by name, like an opcode missing here.
OPERATIONS = {
    ca.OP_ADD: ("add", 2, "add"), ca.OP_SUB: ("sub", 2, "add"), ca.OP_NEG: ("neg", 1, "add"),
    ca.OP_TWICE: ("twice", 1, "add"),
    ca.OP_MUL: ("mul", 2, "mul"), ca.OP_SQ: ("sq", 1, "mul"),
    ca.OP_DIV: ("div", 2, "div"), ca.OP_INV: ("inv", 1, "div"),
    ca.OP_SQRT: ("sqrt", 1, "sqrt"),
    ca.OP_LOG: ("log", 1, "log"),
    ca.OP_EXP: ("exp", 1, "trig"), ca.OP_SIN: ("sin", 1, "trig"), ca.OP_COS: ("cos", 1, "trig"),
    ca.OP_TANH: ("tanh", 1, "trig"),
    ca.OP_TAN: (None, 1, "trig"), ca.OP_ATAN2: ("atan2", 2, "trig"), ca.OP_ATAN: (None, 1, "trig"),
    ca.OP_ASIN: ("asin", 1, "trig"), ca.OP_ACOS: (None, 1, "trig"),
    ca.OP_LT: ("lt", 2, "compare"), ca.OP_LE: ("le", 2, "compare"), ca.OP_EQ: ("eq", 2, "compare"),
    ca.OP_NE: ("ne", 2, "compare"), ca.OP_NOT: ("not", 1, "compare"), ca.OP_AND: ("and", 2, "compare"),
    ca.OP_OR: ("or", 2, "compare"), ca.OP_IF_ELSE_ZERO: ("if_else_zero", 2, "compare"),
    ca.OP_SIGN: ("sign", 1, "compare"), ca.OP_FABS: ("fabs", 1, "compare"), ca.OP_FMIN: ("fmin", 2, "compare"),
    ca.OP_FMAX: ("fmax", 2, "compare"),
}
# CasADi opcode -> (IR name, number of operands) of what the emitters implement
OPCODES = {op: (name, arity) for op, (name, arity, _) in OPERATIONS.items() if name is not None}
_OP_NAMES = {getattr(ca, k): k for k in dir(ca) if k.startswith("OP_")}


class UnsupportedOperation(ValueError):
    """A CasADi operation that no emitter implements (or that one emitter lacks)."""


@dataclass(frozen=True)
class Op:
    """One statement: ``locals[out] = code(locals[args])``; input/output/const carry more."""
    code: str                    # an OPCODES name, or "input", "output", "const"
    out: int = -1                # local written (-1 for "output")
    args: tuple[int, ...] = ()   # locals read
    port: int = -1               # input or output port
    index: int = -1              # dense (column-major) element of that port
    value: float = 0.0           # the constant of "const"
    callee: str = ""             # "call": the name of the function called (a kernel of ``callees``)
    outs: tuple[int, ...] = ()   # "call": the locals its output elements go to (-1: not used)


@dataclass(frozen=True)
class PortShape:
    name: str
    numel: int                   # rows * cols, column-major


@dataclass(frozen=True)
class Kernel:
    name: str
    n_locals: int
    inputs: tuple[PortShape, ...]
    outputs: tuple[PortShape, ...]
    ops: tuple[Op, ...]
    zeros: tuple[tuple[int, int], ...]   # (output port, element) never computed: structurally 0
    callees: tuple["Kernel", ...] = ()   # the functions "call" ops call, callees of callees first

    def work(self) -> int:
        """Operations per call, those of the functions called included (the cost the header shows)."""
        inner = {c.name: c.work() for c in self.callees}
        return sum(inner[op.callee] if op.code == "call" else 1 for op in self.ops)

    def codes(self) -> set[str]:
        """The operations it and the functions it calls use."""
        return {op.code for op in self.ops}.union(*(c.codes() for c in self.callees))

    def last_input(self) -> int:
        """Position of the last input read (-1 if none): outputs written later may alias inputs."""
        return max((k for k, op in enumerate(self.ops) if op.code == "input"), default=-1)


def _dense_index(sp: ca.Sparsity, nz: int) -> int:
    return sp.row()[nz] + sp.size1() * sp.get_col()[nz]


def _called(f: ca.Function, k: int, sx: list) -> ca.Function:
    """The function instruction ``k`` (a call) calls; its ports must be dense (the emitters pass arrays)."""
    g = ca.SX(sx[k]).which_function()
    ports = [g.sparsity_in(i) for i in range(g.n_in())] + [g.sparsity_out(i) for i in range(g.n_out())]
    if not all(sp.is_dense() for sp in ports):
        raise UnsupportedOperation(f"{f.name()}: instruction {k} calls {g.name()}, whose ports are not dense")
    return g


def kernel(f: ca.Function) -> Kernel:
    """Read an SX function into the intermediate form; an unknown operation is an error naming it."""
    if not f.is_a("SXFunction"):
        raise TypeError(f"{f.name()}: the emitters read SX functions, not {f.class_name()}")
    ops, written, callees, sx = [], set(), {}, None
    for k in range(f.n_instructions()):
        code, args, outs = f.instruction_id(k), f.instruction_input(k), f.instruction_output(k)
        if code == ca.OP_CALL:
            sx = f.instructions_sx() if sx is None else sx
            g = _called(f, k, sx)
            if g.name() not in callees:
                callees[g.name()] = kernel(g)
            ops.append(Op("call", args=tuple(args), callee=g.name(), outs=tuple(outs)))
        elif code == ca.OP_INPUT:
            port, nz = args
            ops.append(Op("input", out=outs[0], port=port, index=_dense_index(f.sparsity_in(port), nz)))
        elif code == ca.OP_OUTPUT:
            port, nz = outs
            index = _dense_index(f.sparsity_out(port), nz)
            written.add((port, index))
            ops.append(Op("output", args=(args[0],), port=port, index=index))
        elif code == ca.OP_CONST:
            ops.append(Op("const", out=outs[0], value=float(f.instruction_constant(k))))
        elif code in OPCODES:
            name, arity = OPCODES[code]
            ops.append(Op(name, out=outs[0], args=tuple(args[:arity])))
        else:
            raise UnsupportedOperation(f"{f.name()}: CasADi operation {_OP_NAMES.get(code, code)} (instruction {k}) "
                                       "is not supported by the emitters")
    outputs = tuple(PortShape(f.name_out(i), f.numel_out(i)) for i in range(f.n_out()))
    zeros = tuple((p, e) for p, shape in enumerate(outputs) for e in range(shape.numel) if (p, e) not in written)
    # the slots used (CasADi's sz_w also counts the work of the functions called)
    n_locals = 1 + max((s for op in ops for s in (op.out, *op.outs, *op.args)),
                       default=-1) if callees else f.sz_w()
    nested = {c.name: c for k in callees.values() for c in k.callees}
    order = tuple({**nested, **callees}.values())
    return Kernel(f.name(), n_locals, tuple(PortShape(f.name_in(i), f.numel_in(i)) for i in range(f.n_in())),
                  outputs, tuple(ops), zeros, order)
