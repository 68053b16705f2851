"""CasADi's own C for the exported functions, rewritten so that it is product code.

CasADi writes the kernels; a few textual rewrites make the result compile under the strict flags,
keep MISRA C:2012's essential-type rules, declare every external function first, and (for
single precision) use float literals and float libm only.
"""
from __future__ import annotations

import re
import tempfile
from pathlib import Path

import casadi as ca


def casadi_source(functions: list[ca.Function], stem: str, real: str, raw: bool = False) -> tuple[str, str]:
    """CasADi's C for the exports and its declarations header; ``raw`` keeps CasADi's text as
    it comes (for the static-analysis before/after comparison)."""
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{stem}.c", {"with_header": True, "casadi_real": real})
        for f in functions:
            cg.add(f)
        cg.generate(str(Path(tmp)) + "/")
        if raw:
            return (Path(tmp) / f"{stem}.c").read_text(), (Path(tmp) / f"{stem}.h").read_text()
        src = _essential_types(_silence_unused((Path(tmp) / f"{stem}.c").read_text()))
        # declare every external function before its definition (MISRA C:2012 rule 8.4)
        src = src.replace("#include <math.h>\n", f'#include <math.h>\n#include "{stem}.h"\n', 1)
        header = (Path(tmp) / f"{stem}.h").read_text()
        if real == "float":
            src, header = _single_precision(src), _single_precision(header)
        return src, header


_CASADI_BODY = re.compile(r"^(static int casadi_f\d+\(const casadi_real\*\* arg, casadi_real\*\* res, "
                          r"casadi_int\* iw, casadi_real\* w, int mem\) \{)$", re.M)
_RELEASE = re.compile(r"^(CASADI_SYMBOL_EXPORT void \w+_release\(int mem\) \{)$", re.M)


_COMPARE = re.compile(r"=\((a\d+)(<=|<|==|!=|>=|>)(a\d+)\);")
_NOT = re.compile(r"=\(!(a\d+)\);")
_LOGIC = re.compile(r"=\((a\d+)(&&|\|\|)(a\d+)\);")
_SELECT = re.compile(r"\((a\d+)\?(a\d+):0\)")
_ARG_READ = re.compile(r"(arg\[\d+\]\? arg\[\d+\]\[\d+\] : )0;")
_HELPER = re.compile(r"^casadi_real (casadi_\w+\(casadi_real)", re.M)
_DECLS = re.compile(r"^  casadi_real (a\d+(?:, a\d+)*);$", re.M)
_SIGN = "return x<0 ? -1 : x>0 ? 1 : x;"


def _essential_types(src: str) -> str:
    """Rewrite CasADi's integer/boolean idioms into same-valued real-typed ones (MISRA C:2012
    rules 10.3, 10.4, 14.4, 8.4/8.7, 12.3): comparisons stored as 1./0., selects on ``!= 0.``,
    typed zero literals, file-local helpers, one declaration per statement."""
    src = _COMPARE.sub(r"=((\1\2\3) ? 1. : 0.);", src)
    src = _NOT.sub(r"=((\1==0.) ? 1. : 0.);", src)
    src = _LOGIC.sub(r"=(((\1!=0.) \2 (\3!=0.)) ? 1. : 0.);", src)
    src = _SELECT.sub(r"((\1!=0.) ? \2 : 0.)", src)
    src = _ARG_READ.sub(r"\g<1>0.;", src)
    src = _HELPER.sub(r"static casadi_real \1", src)
    src = src.replace(_SIGN, "return (x<0.) ? -1. : ((x>0.) ? 1. : x);")
    # fmax as a select, with fmax's NaN rule (the non-NaN operand wins) and, for equal operands,
    # glibc's choice of y: no libm call (fmax is a call on x86-64 without -ffast-math and fmaxf
    # one on the M4F), same values as the CasADi VM's std::fmax
    src = src.replace("return fmax(x, y);", "return ((x > y) || (y != y)) ? x : y;")
    return _DECLS.sub(lambda m: "\n".join(f"  casadi_real {v};" for v in m.group(1).split(", ")), src)


def _silence_unused(src: str) -> str:
    """CasADi's kernels take (arg, res, iw, w, mem) whether they use them or not; mark them used
    so the code builds under -Wall -Wextra -Werror."""
    src = _CASADI_BODY.sub(r"\1\n  (void)arg; (void)res; (void)iw; (void)w; (void)mem;", src)
    return _RELEASE.sub(r"\1\n  (void)mem;", src)


_FLOAT_LITERAL = re.compile(r"(?<![\w.])(\d+\.\d*(?:[eE][+-]?\d+)?)(?![\w.])")
_LIBM = re.compile(r"\b(sqrt|sin|cos|tan|tanh|exp|log|fabs|fmax|fmin|atan2|atan|asin|acos|sinh|cosh|pow|floor|"
                   r"ceil|fmod|erf)\(")


def _single_precision(src: str) -> str:
    """CasADi writes double literals and double libm calls even with casadi_real = float; on a
    single-precision FPU each would promote to software double. Rewrite both to float."""
    return _LIBM.sub(r"\1f(", _FLOAT_LITERAL.sub(r"\1f", src))


def work_sizes(src: str, name: str) -> dict[str, int]:
    """The work sizes the generated C itself reports (SX kernels keep their temporaries in
    locals, so the C needs less than the CasADi VM's ``sz_w``)."""
    body = re.search(rf"int {name}_work\(.*?\{{(.*?)return 0;", src, re.S)
    if body is None:
        raise ValueError(f"{name}: no work-size function in the generated source")
    return {k: int(v) for k, v in re.findall(r"\*(sz_\w+) = (\d+);", body.group(1))}
