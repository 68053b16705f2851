"""Export: CasADi functions -> one C99 source, a documented header, flat wrappers and CMake.

Layout of ``DIR`` for an arm named ``NAME``:
  NAME_casadi.c   CasADi's generated code (internal symbols prefixed ``NAME_casadi_``)
  NAME_casadi.h   CasADi's declarations of it (included by NAME_casadi.c)
  NAME.c          flat wrappers ``NAME_<fn>_eval(inputs..., outputs..., work)`` (template)
  NAME.h          the header: every function's inputs/outputs with sizes and units (template)
  CMakeLists.txt  a static library target ``NAME`` (template)
Files are rendered into a temporary folder first and moved into place only when all succeeded.
"""
from __future__ import annotations

import re
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import jinja2

from . import __version__
from .arm import Arm
from .trajectory import reference_columns

TEMPLATES = Path(__file__).resolve().parent.parent / "templates"


@dataclass(frozen=True)
class Port:
    """One input or output of an exported function."""
    name: str
    unit: str
    doc: str


@dataclass(frozen=True)
class Export:
    """A CasADi function and its documentation, as the header shows it."""
    function: ca.Function
    summary: str
    inputs: tuple[Port, ...]
    outputs: tuple[Port, ...]


def check_ports(e: Export) -> None:
    f = e.function
    names_in, names_out = [p.name for p in e.inputs], [p.name for p in e.outputs]
    if names_in != f.name_in() or names_out != f.name_out():
        raise ValueError(f"{f.name()}: documented ports {names_in}->{names_out} != {f.name_in()}->{f.name_out()}")


def _casadi_source(exports: list[Export], stem: str, real: str, raw: bool = False) -> tuple[str, str]:
    """CasADi's C for the exports and its declarations header; ``raw`` keeps CasADi's text as
    it comes (for the static-analysis before/after comparison)."""
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{stem}.c", {"with_header": True, "casadi_real": real})
        for e in exports:
            cg.add(e.function)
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


def _port_view(f: ca.Function, i: int, port: Port, output: bool) -> dict:
    sp = f.sparsity_out(i) if output else f.sparsity_in(i)
    if not sp.is_dense():
        raise ValueError(f"{f.name()}: port {port.name} is sparse; export expects dense ports")
    rows, cols = sp.size()
    return dict(name=port.name, unit=port.unit, doc=port.doc, numel=rows * cols,
                shape=f"{rows}" if cols == 1 else f"{rows}x{cols} (column-major)")


def work_sizes(src: str, name: str) -> dict[str, int]:
    """The work sizes the generated C itself reports (SX kernels keep their temporaries in
    locals, so the C needs less than the CasADi VM's ``sz_w``)."""
    body = re.search(rf"int {name}_work\(.*?\{{(.*?)return 0;", src, re.S)
    if body is None:
        raise ValueError(f"{name}: no work-size function in the generated source")
    return {k: int(v) for k, v in re.findall(r"\*(sz_\w+) = (\d+);", body.group(1))}


def _function_view(e: Export, src: str) -> dict:
    f = e.function
    sizes = work_sizes(src, f.name())
    return dict(name=f.name(), macro=f.name().upper(), summary=e.summary,
                inputs=[_port_view(f, i, p, False) for i, p in enumerate(e.inputs)],
                outputs=[_port_view(f, i, p, True) for i, p in enumerate(e.outputs)],
                n_instructions=f.n_instructions(), n_locals=f.sz_w(), **sizes)


def arm_hash(arm: Arm) -> str:
    """sha256 of the arm file's bytes (the description the code was generated from)."""
    return arm.sha256


def render(arm: Arm, exports: list[Export], precision: str = "double", raw: bool = False) -> dict[str, str]:
    """File name -> contents, nothing written."""
    for e in exports:
        check_ports(e)
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(TEMPLATES), undefined=jinja2.StrictUndefined,
                             keep_trailing_newline=True, trim_blocks=True, lstrip_blocks=True)
    real = "double" if precision == "double" else "float"
    source, casadi_header = _casadi_source(exports, f"{arm.name}_casadi", real, raw)
    context = dict(name=arm.name, guard=f"{arm.name.upper()}_H", prefix=arm.name.upper(), real=real,
                   real_is_double=int(real == "double"),
                   version=__version__, casadi_version=ca.__version__, arm_file=Path(arm.source).name,
                   arm_sha256=arm_hash(arm), n_joints=arm.n,
                   reference_header=",".join(reference_columns(arm)),
                   functions=[_function_view(e, source) for e in exports])
    return {
        f"{arm.name}_casadi.c": source,
        f"{arm.name}_casadi.h": casadi_header,
        f"{arm.name}.h": env.get_template("model.in.h").render(context),
        f"{arm.name}.c": env.get_template("model.in.c").render(context),
        "CMakeLists.txt": env.get_template("CMakeLists.in.txt").render(context),
    }


def write(files: dict[str, str], out: Path) -> list[Path]:
    """Write all files or none: render to a temporary sibling folder, then move into place."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=out.parent, prefix=f".{out.name}.") as tmp:
        for name, text in files.items():
            (Path(tmp) / name).write_text(text)
        out.mkdir(exist_ok=True)
        written = []
        for name in files:
            shutil.move(str(Path(tmp) / name), out / name)   # same filesystem: a rename
            written.append(out / name)
    return written
