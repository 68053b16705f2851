"""Export: CasADi functions -> the files of one generated model folder, all or nothing.

Layout of ``DIR`` for an arm named ``NAME``:
  NAME_casadi.c   CasADi's generated code (internal symbols prefixed ``NAME_casadi_``)
  NAME_casadi.h   CasADi's declarations of it (included by NAME_casadi.c)
  NAME.c          flat wrappers ``NAME_<fn>_eval(inputs..., outputs..., work)`` (template)
  NAME.h          the header: every function's inputs/outputs with sizes and units (template)
  CMakeLists.txt  a static library target ``NAME`` (template)
The templates (``templates/*.in.*``) hold no logic beyond loops over what ``render`` prepares.
"""
from __future__ import annotations

import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import jinja2

from ..version import __version__
from ..description.model import Arm, joint_units
from ..description.settings import Setup
from ..model.drives import MODES
from ..paths import TEMPLATES
from ..tools import STRICT_C_FLAGS
from .c_source import casadi_source, work_sizes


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


def reference_columns(arm: Arm) -> list[str]:
    """Column names, with units, of the reference table the harness reads (its header line)."""
    cols = ["t[s]"]
    for k, name in enumerate(("q_d", "qd_d", "qdd_d")):
        cols += [f"{name}{i}[{joint_units(link)[k]}]" for i, link in enumerate(arm.links)]
    return cols + ["p_x[m]", "p_y[m]", "p_z[m]"]


def _port_view(f: ca.Function, i: int, port: Port, output: bool) -> dict:
    sp = f.sparsity_out(i) if output else f.sparsity_in(i)
    if not sp.is_dense():
        raise ValueError(f"{f.name()}: port {port.name} is sparse; export expects dense ports")
    rows, cols = sp.size()
    return dict(name=port.name, unit=port.unit, doc=port.doc, numel=rows * cols,
                shape=f"{rows}" if cols == 1 else f"{rows}x{cols} (column-major)")


def _function_view(e: Export, src: str) -> dict:
    f = e.function
    sizes = work_sizes(src, f.name())
    return dict(name=f.name(), macro=f.name().upper(), summary=e.summary,
                inputs=[_port_view(f, i, p, False) for i, p in enumerate(e.inputs)],
                outputs=[_port_view(f, i, p, True) for i, p in enumerate(e.outputs)],
                n_instructions=f.n_instructions(), n_locals=f.sz_w(), work_size=max(1, sizes["sz_w"]),
                **sizes)


def _real_literal(value: float, real: str) -> str:
    return repr(float(value)) + ("f" if real == "float" else "")


def _joints_view(arm: Arm) -> list[dict]:
    return [dict(index=i, joint=link.joint, prismatic=int(link.joint == "prismatic"),
                 position=u[0], velocity=u[1], effort="N" if link.joint == "prismatic" else "N m")
            for i, (link, u) in enumerate(zip(arm.links, map(joint_units, arm.links)))]


def render(setup: Setup, exports: list[Export], precision: str = "double", raw: bool = False) -> dict[str, str]:
    """File name -> contents, nothing written. ``raw`` keeps CasADi's text unrewritten."""
    for e in exports:
        check_ports(e)
    arm, period = setup.arm, setup.controller.control_period
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(TEMPLATES), undefined=jinja2.StrictUndefined,
                             keep_trailing_newline=True, trim_blocks=True, lstrip_blocks=True)
    real = "double" if precision == "double" else "float"
    source, casadi_header = casadi_source([e.function for e in exports], f"{arm.name}_casadi", real, raw)
    period_ns = period * 1e9
    context = dict(name=arm.name, guard=f"{arm.name.upper()}_H", prefix=arm.name.upper(), real=real,
                   real_is_double=int(real == "double"), version=__version__, casadi_version=ca.__version__,
                   arm_file=Path(arm.source).name, arm_sha256=arm.sha256, n_joints=arm.n,
                   joints=_joints_view(arm), reference_header=",".join(reference_columns(arm)),
                   control_period=_real_literal(period, real),
                   control_period_ns=int(round(period_ns)) if abs(period_ns - round(period_ns)) < 1e-6 else None,
                   modes=[dict(name=k.upper(), initialiser=", ".join(_real_literal(v, real) for v in m))
                          for k, m in MODES.items()],
                   strict_flags=" ".join(STRICT_C_FLAGS[1:]),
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
