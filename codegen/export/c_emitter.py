"""C99 from the intermediate form: a table from operation to expression, plus the function frame.

Each kernel becomes the body of ``NAME_fn_eval`` (template ``model.in.c``): one local per CasADi
work slot, one statement per operation, in CasADi's order, so the values equal CasADi's bit for
bit. Outputs written before the last input is read go through locals and are stored at the end,
so outputs may alias inputs. Single precision uses float literals and float libm only.
A ``call`` (the plant's ODE once per Runge-Kutta stage) copies its operands into arrays, calls the
callee's emitted function (``helper``: static, in the same file; with lanes, the callee over the same
lanes) and copies the results back: the callee's statements are CasADi's too, so values stay equal.
"""
from __future__ import annotations

import math

from .ir import Kernel, Op, UnsupportedOperation

# {0}, {1}: operand locals; {one}, {zero}, {two}: real literals; {f}: the libm suffix ("" or "f")
C_OPS = {
    "add": "{0} + {1}", "sub": "{0} - {1}", "mul": "{0} * {1}", "div": "{0} / {1}", "inv": "{one} / {0}", "neg": "-{0}",
    "sq": "{0} * {0}", "twice": "{two} * {0}",
    "sqrt": "sqrt{f}({0})", "log": "log{f}({0})", "exp": "exp{f}({0})", "sin": "sin{f}({0})", "cos": "cos{f}({0})", "tanh": "tanh{f}({0})",
    "atan2": "atan2{f}({0}, {1})", "asin": "asin{f}({0})",   # the hang log's roll, pitch, yaw (not in ST)
    "fabs": "fabs{f}({0})",
    # sign(0) = 0 and sign(NaN) = NaN, as CasADi; fmax/fmin: the non-NaN operand wins, x on a tie
    # (+0 vs -0: CasADi's fmax(x, y) is glibc's, "x >= y ? x : ..."; not maxsd's y), no libm call; the
    # NaN test is on y, which is often a constant the compiler folds (fmax(x, 0): one compare)
    "sign": "({0} < {zero}) ? -{one} : (({0} > {zero}) ? {one} : {0})",
    "fmax": "(({0} >= {1}) || ({1} != {1})) ? {0} : {1}",
    "fmin": "(({0} <= {1}) || ({1} != {1})) ? {0} : {1}",
    "lt": "({0} < {1}) ? {one} : {zero}", "le": "({0} <= {1}) ? {one} : {zero}",
    "eq": "({0} == {1}) ? {one} : {zero}", "ne": "({0} != {1}) ? {one} : {zero}",
    "not": "({0} == {zero}) ? {one} : {zero}",
    "and": "(({0} != {zero}) && ({1} != {zero})) ? {one} : {zero}",
    "or": "(({0} != {zero}) || ({1} != {zero})) ? {one} : {zero}",
    "if_else_zero": "({0} != {zero}) ? {1} : {zero}",
}


def c_literal(value: float, precision: str) -> str:
    if not math.isfinite(value):
        raise UnsupportedOperation(f"constant {value} has no C literal")
    return repr(float(value)) + ("f" if precision == "float" else "")


def _local(k: int, lane: str = "") -> str:
    return f"r{k}{lane}"


def helper_name(callee: str, lanes: int) -> str:
    """The C name of a called function's body (``callee`` over ``lanes`` lanes)."""
    return f"{callee}_x{lanes}" if lanes > 1 else f"{callee}_body"


def _call(op: Op, kernel: Kernel, precision: str, lanes: int) -> str:
    """A call: operands into arrays, the callee, results back (structure of arrays with lanes)."""
    callee = next(c for c in kernel.callees if c.name == op.callee)
    real = "float" if precision == "float" else "double"
    decls, puts, gets, names, k = [], [], [], [], 0
    for i, port in enumerate(callee.inputs):
        decls.append(f"{real} a{i}[{port.numel * lanes}];")
        names.append(f"a{i}")
        for e in range(port.numel):
            puts.append((f"a{i}[{e * lanes} + l]" if lanes > 1 else f"a{i}[{e}]", op.args[k]))
            k += 1
    k = 0
    for i, port in enumerate(callee.outputs):
        decls.append(f"{real} b{i}[{port.numel * lanes}];")
        names.append(f"b{i}")
        for e in range(port.numel):
            if op.outs[k] >= 0:
                gets.append((_local(op.outs[k], "[l]" if lanes > 1 else ""), f"b{i}[{e * lanes} + l]" if lanes > 1
                             else f"b{i}[{e}]"))
            k += 1
    lane = "[l]" if lanes > 1 else ""
    put = " ".join(f"{dst} = {_local(src, lane)};" for dst, src in puts)
    get = " ".join(f"{dst} = {src};" for dst, src in gets)
    if lanes > 1:
        put, get = (f"for (int l = 0; l < {lanes}; ++l) {{ {text} }}" for text in (put, get))
    return "{ " + " ".join(decls) + f" {put} (void){helper_name(callee.name, lanes)}({', '.join(names)}); {get} }}"


def _statement(op: Op, kernel: Kernel, deferred: dict, tokens: dict, precision: str, lanes: int = 1) -> str:
    """One operation; with ``lanes`` > 1 every local is an array over the lanes and each port
    element i of lane l is at ``[i * lanes + l]`` (structure of arrays)."""
    lane = "[l]" if lanes > 1 else ""

    def element(index: int) -> str:
        return f"{index * lanes} + l" if lanes > 1 else f"{index}"
    out = _local(op.out, lane)
    if op.code == "call":
        return _call(op, kernel, precision, lanes)
    if op.code == "input":
        return f"{out} = {kernel.inputs[op.port].name}[{element(op.index)}];"
    if op.code == "const":
        return f"{out} = {c_literal(op.value, precision)};"
    if op.code == "output":
        target = deferred.get((op.port, op.index))
        target = target + lane if target else f"{kernel.outputs[op.port].name}[{element(op.index)}]"
        return f"{target} = {_local(op.args[0], lane)};"
    if op.code not in C_OPS:
        raise UnsupportedOperation(f"{kernel.name}: operation '{op.code}' has no C form")
    return f"{out} = " + C_OPS[op.code].format(*(_local(a, lane) for a in op.args), **tokens) + ";"


def c_function(kernel: Kernel, precision: str, lanes: int = 1) -> dict:
    """What the template needs for one function: locals, statements, the final stores.
    ``lanes`` > 1: the same function on ``lanes`` independent inputs per call, each statement a
    loop over the lanes (a compiler vectorises it: SIMD across lanes)."""
    tokens = {name: c_literal(v, precision) for name, v in (("one", 1.0), ("zero", 0.0), ("two", 2.0))}
    tokens["f"] = "f" if precision == "float" else ""
    last_input = kernel.last_input()
    deferred = {(op.port, op.index): f"o{op.port}_{op.index}"
                for k, op in enumerate(kernel.ops) if op.code == "output" and k < last_input}
    body = [_statement(op, kernel, deferred, tokens, precision, lanes) for op in kernel.ops]
    calls = [k for k, op in enumerate(kernel.ops) if op.code == "call"]
    stores = [f"{kernel.outputs[p].name}[{e}] = {local};" for (p, e), local in deferred.items()]
    stores += [f"{kernel.outputs[p].name}[{e}] = {tokens['zero']};" for p, e in kernel.zeros]
    if lanes > 1:
        loop = f"for (int l = 0; l < {lanes}; ++l) {{ "
        body = [b if k in calls else loop + b + " }" for k, b in enumerate(body)]
        stores = [loop + f"{kernel.outputs[p].name}[{e * lanes} + l] = {local}[l]; }}" for (p, e), local in deferred.items()]
        stores += [loop + f"{kernel.outputs[p].name}[{e * lanes} + l] = {tokens['zero']}; }}" for p, e in kernel.zeros]
    read = {op.port for op in kernel.ops if op.code == "input"}
    unused = [p.name for i, p in enumerate(kernel.inputs) if i not in read]
    size = f"[{lanes}]" if lanes > 1 else ""
    return {"locals": [_local(k) + size for k in range(kernel.n_locals)] + [d + size for d in deferred.values()],
            "unused": unused, "body": body, "stores": stores,
            "helpers": [helper(c, precision, lanes) for c in kernel.callees]}


def helper(callee: Kernel, precision: str, lanes: int = 1) -> dict:
    """A called function as the template emits it: static, its ports arrays over ``lanes`` lanes."""
    c = c_function(callee, precision, lanes)
    return {"name": helper_name(callee.name, lanes), "c": c,
            "inputs": [{"name": p.name, "numel": p.numel * lanes} for p in callee.inputs],
            "outputs": [{"name": p.name, "numel": p.numel * lanes} for p in callee.outputs]}
