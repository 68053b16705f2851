"""IEC 61131-3 Structured Text from the intermediate form: a table from operation to expression,
plus the function-block frame (templates ``model.in.st`` and, for PLCopen TC6 XML, ``model.in.xml``).

Each exported C function ``NAME_fn`` (except simulation-only ones) becomes a FUNCTION_BLOCK of the
same name: VAR_INPUT are the C inputs in order, VAR_OUTPUT the C outputs, each an
``ARRAY[0..k-1] OF LREAL`` (``REAL`` for single precision), matrices flattened column-major; the
body is CasADi's operation sequence on LREAL locals ``r0, r1, ...``, so with LREAL the block
computes exactly what the C does. What IEC lacks is built from standard functions with the same
values: ``fmax``/``fmin`` with their NaN rule and ``sign`` from SEL, comparisons stored as 1.0/0.0,
``fabs`` as ``ABS(x) + 0.0`` (ABS keeps the sign of -0.0, fabs does not), ``tanh`` as a helper
FUNCTION. A port whose name is an IEC 61131-3 keyword or standard function, function block or
type name gets the suffix ``_io`` (``integral`` -> ``integral_io``, ``dt`` -> ``dt_io``).
"""
from __future__ import annotations

import math

from .ir import Kernel, Op, UnsupportedOperation

# Keywords, elementary types, standard functions and function blocks of IEC 61131-3 (and the
# library that ships with matiec/Beremiz): names a port must not take. Compared upper-case.
RESERVED = frozenset("""
ABS ACOS ACTION ADD AND ANY ANY_BIT ANY_DATE ANY_DERIVED ANY_ELEMENTARY ANY_INT ANY_MAGNITUDE ANY_NUM
ANY_REAL ANY_STRING ARRAY ASIN AT ATAN BOOL BY BYTE CASE CHAR CONCAT CONFIGURATION CONSTANT COS CTD
CTU CTUD DATE DATE_AND_TIME DELETE DERIVATIVE DINT DIV DO DT DWORD ELSE ELSIF EN END_ACTION END_CASE
END_CONFIGURATION END_FOR END_FUNCTION END_FUNCTION_BLOCK END_IF END_PROGRAM END_REPEAT END_RESOURCE
END_STEP END_STRUCT END_TRANSITION END_TYPE END_VAR END_WHILE ENO EQ EXIT EXP EXPT F_EDGE F_TRIG
FALSE FIND FOR FROM FUNCTION FUNCTION_BLOCK GE GT HYSTERESIS IF INITIAL_STEP INSERT INT INTEGRAL
INTERVAL LE LEFT LEN LIMIT LINT LN LOG LREAL LT LWORD MAX MID MIN MOD MOVE MUL MUX NE NON_RETAIN NOT OF
ON OR PID PRIORITY PROGRAM R_EDGE R_TRIG RAMP READ_ONLY READ_WRITE REAL REPEAT REPLACE RESOURCE RETAIN
RETURN RIGHT ROL ROR RS RTC SEL SEMA SHL SHR SIN SINGLE SINT SQRT SR STEP STRING STRUCT SUB TAN TASK
THEN TIME TIME_OF_DAY TO TOD TOF TON TP TRANSITION TRUE TRUNC TYPE UDINT UINT ULINT UNTIL USINT VAR
VAR_ACCESS VAR_CONFIG VAR_EXTERNAL VAR_GLOBAL VAR_INPUT VAR_IN_OUT VAR_OUTPUT VAR_TEMP WCHAR WHILE WITH
WORD WSTRING XOR
""".split())
RENAME_SUFFIX = "_io"

# {0}, {1}: operand locals; {one}/{zero}/{two}: literals; {tanh}: the helper function's name
ST_OPS = {
    "add": "{0} + {1}", "sub": "{0} - {1}", "mul": "{0} * {1}", "div": "{0} / {1}", "inv": "{one} / {0}", "neg": "-{0}",
    "sq": "{0} * {0}", "twice": "{two} * {0}",
    "sqrt": "SQRT({0})", "log": "LN({0})", "exp": "EXP({0})", "sin": "SIN({0})", "cos": "COS({0})", "tanh": "{tanh}({0})",
    "fabs": "ABS({0}) + {zero}",
    "sign": "SEL({0} < {zero}, SEL({0} > {zero}, {0}, {one}), -{one})",
    "fmax": "SEL(({0} >= {1}) OR ({1} <> {1}), {1}, {0})",
    "fmin": "SEL(({0} <= {1}) OR ({1} <> {1}), {1}, {0})",
    "lt": "SEL({0} < {1}, {zero}, {one})", "le": "SEL({0} <= {1}, {zero}, {one})",
    "eq": "SEL({0} = {1}, {zero}, {one})", "ne": "SEL({0} <> {1}, {zero}, {one})",
    "not": "SEL({0} = {zero}, {zero}, {one})",
    "and": "SEL(({0} <> {zero}) AND ({1} <> {zero}), {zero}, {one})",
    "or": "SEL(({0} <> {zero}) OR ({1} <> {zero}), {zero}, {one})",
    "if_else_zero": "SEL({0} <> {zero}, {zero}, {1})",
}


def st_type(precision: str) -> str:
    return "LREAL" if precision == "double" else "REAL"


def st_name(name: str) -> str:
    """The port's IEC name: unchanged, or with RENAME_SUFFIX when it is reserved."""
    return name + RENAME_SUFFIX if name.upper() in RESERVED else name


# matiec range-checks a real literal with strtof whatever its type (main.hh's `#if (real64_tX ==
# float)` compares undefined macros, always true), so it refuses 1E300 or 1E-300 in an LREAL; a
# literal outside this range becomes an exact product of literals inside it.
MATIEC_LITERAL_RANGE = (2.0 ** -120, 2.0 ** 120)
POWER_STEP = 120


def _decimal(value: float) -> str:
    text = repr(float(value)).upper()
    mantissa, _, exponent = text.partition("E")
    if "." not in mantissa:
        mantissa += ".0"
    return mantissa + (f"E{exponent}" if exponent else "")


def st_literal(value: float) -> str:
    """An IEC real literal (digits '.' digits, exponent with E) of the exact double; outside
    MATIEC_LITERAL_RANGE, ``(m * 2^s1 * 2^s2 ...)``: each step a power of two, every partial
    product a normal double, so the product is exactly the value (subnormals included)."""
    if not math.isfinite(value):
        raise UnsupportedOperation(f"constant {value} has no IEC 61131-3 literal")
    low, high = MATIEC_LITERAL_RANGE
    if value == 0 or low <= abs(value) <= high:
        return _decimal(value)
    mantissa, exponent = math.frexp(value)
    factors = [_decimal(mantissa)]
    while exponent != 0:
        step = max(-POWER_STEP, min(POWER_STEP, exponent))
        factors.append(_decimal(2.0 ** step))
        exponent -= step
    return "(" + " * ".join(factors) + ")"


def _statement(op: Op, k: Kernel, names: dict, tokens: dict) -> str:
    if op.code == "input":
        return f"r{op.out} := {names['in'][op.port]}[{op.index}];"
    if op.code == "const":
        return f"r{op.out} := {st_literal(op.value)};"
    if op.code == "output":
        return f"{names['out'][op.port]}[{op.index}] := r{op.args[0]};"
    if op.code not in ST_OPS:
        raise UnsupportedOperation(f"{k.name}: operation '{op.code}' has no Structured Text form")
    return f"r{op.out} := " + ST_OPS[op.code].format(*(f"r{a}" for a in op.args), **tokens) + ";"


def st_function_block(k: Kernel, docs: dict, prefix: str) -> dict:
    """What the templates need for one FUNCTION_BLOCK: ports (renamed), locals, statements."""
    names = {"in": [st_name(p.name) for p in k.inputs], "out": [st_name(p.name) for p in k.outputs]}
    taken = [n.upper() for n in names["in"] + names["out"]]
    if len(set(taken)) != len(taken):
        raise UnsupportedOperation(f"{k.name}: port names collide in IEC's case-insensitive names: {taken}")
    tokens = {"one": "1.0", "zero": "0.0", "two": "2.0", "tanh": f"{prefix}_tanh"}
    body = [_statement(op, k, names, tokens) for op in k.ops]
    body += [f"{names['out'][p]}[{e}] := 0.0;" for p, e in k.zeros]
    port = lambda p, n: {"name": n, "c_name": p.name, "upper": p.numel - 1, "numel": p.numel,  # noqa: E731
                         "doc": docs.get(p.name, "")}
    return {"name": k.name, "inputs": [port(p, n) for p, n in zip(k.inputs, names["in"])],
            "outputs": [port(p, n) for p, n in zip(k.outputs, names["out"])],
            "locals": [f"r{i}" for i in range(k.n_locals)], "body": body, "uses_tanh": "tanh" in k.codes()}


def tanh_function(prefix: str, real: str) -> dict:
    """tanh from ABS, EXP and SEL: x (1 - x^2/3 (1 - 2x^2/5)) below |x| = 0.004 (series error
    < 1e-16), else sign(x) (1 - e) / (1 + e) with e = EXP(-2|x|) (no overflow; ~1e-14 relative)."""
    return {"name": f"{prefix}_tanh", "type": real, "inputs": [("x", real)], "locals": [("a", real), ("e", real)],
            "body": ["a := ABS(x);",
                     "e := EXP(-2.0 * a);",
                     f"{prefix}_tanh := SEL(a < 0.004, SEL(x < 0.0, (1.0 - e) / (1.0 + e), (e - 1.0) / (1.0 + e)),"
                     " x * (1.0 - x * x / 3.0 * (1.0 - 0.4 * x * x)));"]}


def controller_block(step: dict, n_state: int, prefix: str, period: float, real: str, p_nominal=()) -> dict:
    """The stateful block a PLC programmer drops into a task: ``controller_step`` with its state
    kept in the instance. Inputs: the step's inputs without ``state``, ``mode`` defaulting to the
    extended SACD with observers, a scalar ``u_limit``, ``reset``, and the runtime parameters ``p``
    (defaulting to ``p_nominal``) when the step takes them; outputs u, P_star, P_hat."""
    by_name = {p["c_name"]: p for p in step["inputs"]}
    measured = [dict(by_name[k], initial="") for k in ("q", "x2", "I", "q_d", "qd_d", "qdd_d")]
    if "p" in by_name:
        values = [st_literal(v) for v in p_nominal]
        measured.append(dict(by_name["p"], initial="[" + ", ".join(values) + "]", values=values))
    mode = dict(by_name["mode"], initial="[1.0, 1.0, 1.0]", values=["1.0"] * 3,
                doc="sacd, observer, extended flags (0.0 or 1.0); default: extended SACD + observers")
    outputs = [p for p in step["outputs"] if p["c_name"] != "state_next"]
    copies_in = [(f"core.{p['name']}", p["name"], p["upper"]) for p in measured + [mode]]
    copies_in.append(("core.state", "state", n_state - 1))
    copies_out = [("state", "core.state_next", n_state - 1)]
    copies_out += [(p["name"], f"core.{p['name']}", p["upper"]) for p in outputs]
    body = ["IF reset THEN", f"  FOR k := 0 TO {n_state - 1} DO", "    state[k] := 0.0;", "  END_FOR;", "END_IF;"]
    for dest, src, upper in copies_in:
        body += [f"FOR k := 0 TO {upper} DO", f"  {dest}[k] := {src}[k];", "END_FOR;"]
    body += ["core.u_limit[0] := u_limit;", "core();"]
    for dest, src, upper in copies_out:
        body += [f"FOR k := 0 TO {upper} DO", f"  {dest}[k] := {src}[k];", "END_FOR;"]
    return {"name": f"{prefix}_controller", "step": step["name"], "real": real, "period": period,
            "inputs": measured + [mode], "outputs": outputs, "n_state": n_state, "body": body}
