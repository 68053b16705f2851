"""Export: CasADi functions -> the files of one generated model folder.

Layout of ``DIR`` for an arm named ``NAME`` (C target):
  NAME.c          what firmware links: the dynamics, the controller and its parts (observer, SACD,
                  PID, ...), ``NAME_<fn>_eval(inputs..., outputs...)`` and CasADi's calling
                  convention ``NAME_<fn>(arg, res, iw, w, mem)``, emitted from the IR (c_emitter)
  NAME_sim.c      the simulation plant (plant steps, the batched plant step), library NAME_sim
  NAME.h          the header: every function's inputs/outputs with sizes and units
  CMakeLists.txt  static library targets ``NAME`` and ``NAME_sim`` (built when linked)
  .uwcodegen-manifest  the files generation wrote (``write`` removes those of an older layout)
The templates (``templates/*.in.*``) hold no logic beyond loops over what ``render`` prepares.
"""
from __future__ import annotations

import math

import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import jinja2

from ..columns import reference_layout
from ..version import GENERATED_TERMS, __version__
from ..description.model import Arm, joint_units
from ..description.parameters import entries as setup_entries, plant_entries
from ..description.settings import Setup
from ..model.adapt import state_layout, state_size
from ..model.drives import MODES
from ..paths import DEFAULT_ARM, TEMPLATES
from ..tools import MATH_C_FLAGS, STRICT_C_FLAGS
from .c_emitter import c_function, c_literal
from .ir import kernel
from .record import record_line
from .st_emitter import controller_block, st_function_block, st_type, tanh_function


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
    simulation_only: bool = False     # not for a controller target (the plant): no PLC block
    lane_function: ca.Function | None = None   # batched export: the one-lane function emitted per lane
    # input elements the finite check holds at a value instead of 0, 0.5, 1: (input, offset, values),
    # e.g. a unit quaternion (1, 0, 0, 0), which cannot be 0
    held: tuple[tuple[int, int, tuple[float, ...]], ...] = ()


def check_ports(e: Export) -> None:
    f = e.function
    names_in, names_out = [p.name for p in e.inputs], [p.name for p in e.outputs]
    if names_in != f.name_in() or names_out != f.name_out():
        raise ValueError(f"{f.name()}: documented ports {names_in}->{names_out} != {f.name_in()}->{f.name_out()}")


def reference_columns(arm: Arm) -> list[str]:
    """Column names, with units, of the reference table the harness reads (its header line)."""
    rates = {"q_d": 0, "qd_d": 1, "qdd_d": 2}       # the unit of q, its rate, its second rate
    cols = []
    for name, _ in reference_layout(arm.n).blocks:
        if name in rates:
            cols += [f"{name}{i}[{joint_units(link)[rates[name]]}]" for i, link in enumerate(arm.links)]
        else:
            cols += ["p_x[m]", "p_y[m]", "p_z[m]"] if name == "p_d" else ["t[s]"]
    return cols


def _port_view(f: ca.Function, i: int, port: Port, output: bool) -> dict:
    """A port as the header shows it: always dense (structural zeros are written as zeros)."""
    rows, cols = (f.sparsity_out(i) if output else f.sparsity_in(i)).size()
    return dict(name=port.name, unit=port.unit, doc=port.doc, numel=rows * cols,
                shape=f"{rows}" if cols == 1 else f"{rows}x{cols} (column-major)")


def lanes(e: Export) -> int:
    """Independent evaluations per call: 1, or the rows of a batched export's inputs."""
    return 1 if e.lane_function is None else e.function.size1_in(0)


def _function_view(e: Export, precision: str) -> dict:
    f, one = e.function, e.lane_function or e.function
    k = kernel(one)
    emitted = c_function(k, precision, lanes(e))
    return dict(name=f.name(), macro=f.name().upper(), summary=e.summary, lanes=lanes(e),
                simulation_only=e.simulation_only,
                inputs=[_port_view(f, i, p, False) for i, p in enumerate(e.inputs)],
                outputs=[_port_view(f, i, p, True) for i, p in enumerate(e.outputs)],
                n_instructions=k.work(), n_locals=(k.n_locals + sum(c.n_locals for c in k.callees)) * lanes(e),
                calls=", ".join(f"{c.name} ({sum(op.callee == c.name for op in k.ops)} calls)" for c in k.callees),
                sz_arg=f.n_in(), sz_res=f.n_out(), c=emitted)


def file_helpers(functions: list[dict]) -> list[dict]:
    """The static functions a file's functions call, each once (by C name), in the order first called."""
    return list({h["name"]: h for f in functions for h in f["c"]["helpers"]}.values())


def _joints_view(arm: Arm) -> list[dict]:
    return [dict(index=i, joint=link.joint, prismatic=int(link.joint == "prismatic"),
                 position=u[0], velocity=u[1], effort="N" if link.joint == "prismatic" else "N m")
            for i, (link, u) in enumerate(zip(arm.links, map(joint_units, arm.links)))]


def _params_view(entries, real: str) -> dict | None:
    """The header's block of a runtime parameter vector (None without entries)."""
    if not entries:
        return None
    return dict(size=len(entries), nominal=", ".join(c_literal(e.nominal, real) for e in entries),
                entries=[dict(index=k, name=e.name, unit=e.unit, nominal=repr(e.nominal), doc=e.doc)
                         for k, e in enumerate(entries)])


def environment(autoescape: bool = False) -> jinja2.Environment:
    """The templates of templates/ (strict: an undefined name is an error); ``terms`` is the licence
    line every generated file states."""
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(TEMPLATES), undefined=jinja2.StrictUndefined,
                             keep_trailing_newline=True, trim_blocks=True, lstrip_blocks=True, autoescape=autoescape)
    env.globals["terms"] = GENERATED_TERMS
    return env


def regenerate_command(setup: Setup, target: str, precision: str) -> str:
    """The command that writes these files again (the built-in arm needs no file argument)."""
    source = Path(setup.arm.source)
    words = ["python -m codegen generate"] + ([] if source.resolve() == DEFAULT_ARM.resolve() else [source.name])
    words += (["--target", target] if target != "c" else []) + (["--precision", precision] if precision != "double" else [])
    return " ".join(words)


def _header_context(setup: Setup) -> dict:
    arm = setup.arm
    return dict(name=arm.name, version=__version__, casadi_version=ca.__version__, arm_file=Path(arm.source).name,
                arm_sha256=arm.sha256)


def _limits_view(setup: Setup, real: str) -> list[dict]:
    """The joint-limit macros (only when the arm gives limits): name -> initialiser, HUGE_VAL for none."""
    if not setup.limits:
        return []

    def literal(v):
        return c_literal(v, real) if math.isfinite(v) else ("-HUGE_VAL" if v < 0 else "HUGE_VAL")
    fields = (("Q_LOWER", "lower", "rad | m"), ("Q_UPPER", "upper", "rad | m"), ("QD_LIMIT", "velocity", "rad/s | m/s"),
              ("EFFORT_LIMIT", "effort", "N m | N"))
    return [dict(name=name, unit=unit, initialiser=", ".join(literal(getattr(lim, key)) for lim in setup.limits))
            for name, key, unit in fields]


def _comment(text: str) -> str:
    """Text that cannot close or open a Structured Text comment."""
    return text.replace("(*", "( *").replace("*)", "* )")


def render_st(setup: Setup, exports: list[Export], precision: str = "double") -> dict[str, str]:
    """NAME.st (Structured Text: FUNCTION / FUNCTION_BLOCK declarations only) and NAME.xml (the same
    POUs as PLCopen TC6 XML 2.01); nothing written. Simulation-only functions are left out."""
    for e in exports:
        check_ports(e)
    name, real = setup.arm.name, st_type(precision)
    blocks = []
    for e in (e for e in exports if not e.simulation_only):
        docs = {p.name: _comment(f"{p.unit}: {p.doc}") for p in (*e.inputs, *e.outputs)}
        blocks.append({**st_function_block(kernel(e.function), docs, name), "summary": _comment(e.summary)})
    step = next((b for b in blocks if b["name"] == f"{name}_controller_step"), None)
    controller = None if step is None else controller_block(
        step, next(p["numel"] for p in step["inputs"] if p["c_name"] == "state"), name,
        setup.controller.control_period, real, [e.nominal for e in setup_entries(setup.arm, setup.controller)])
    renamed = sorted({f"{p['c_name']} -> {p['name']}" for b in blocks for p in (*b["inputs"], *b["outputs"])
                      if p["name"] != p["c_name"]})
    helpers = [tanh_function(name, real)] if any(b["uses_tanh"] for b in blocks) else []
    context = dict(_header_context(setup), real=real, blocks=blocks, controller=controller, helpers=helpers,
                   renamed=renamed, regenerate=regenerate_command(setup, "st", precision),
                   record=record_line(setup, "st", precision))
    return {f"{name}.st": environment().get_template("model.in.st").render(context),
            f"{name}.xml": environment(autoescape=True).get_template("model.in.xml").render(context)}



def _state_view(arm, c) -> list[dict]:
    """The controller state's blocks with their offsets (NAME_STATE_<NAME> macros)."""
    view, offset = [], 0
    for name, size, unit, doc in state_layout(arm, c):
        view.append(dict(name=name.upper(), offset=offset, size=size, unit=unit, doc=doc))
        offset += size
    return view

def c_context(setup: Setup, exports: list[Export], precision: str = "double") -> dict:
    """What the C templates render: the header's facts and every function emitted (``render`` and
    ``render_units`` take it, so that emitting is done once for both)."""
    for e in exports:
        check_ports(e)
    arm, period = setup.arm, setup.controller.control_period
    real = "double" if precision == "double" else "float"
    period_ns = period * 1e9
    context = dict(_header_context(setup), guard=f"{arm.name.upper()}_H", prefix=arm.name.upper(), real=real,
                   real_is_double=int(real == "double"), n_joints=arm.n,
                   joints=_joints_view(arm), reference_header=",".join(reference_columns(arm)),
                   control_period=c_literal(period, real),
                   zeros=[c_literal(0.0, real)] * max(e.function.numel_in(i) for e in exports
                                                      for i in range(e.function.n_in())),
                   control_period_ns=int(round(period_ns)) if abs(period_ns - round(period_ns)) < 1e-6 else None,
                   modes=[dict(name=k.upper(), initialiser=", ".join(c_literal(v, real) for v in m))
                          for k, m in MODES.items()],
                   state_size=state_size(arm, setup.controller),
                   state_blocks=_state_view(arm, setup.controller),
                   strict_flags=" ".join(STRICT_C_FLAGS[1:]), math_flags=" ".join(MATH_C_FLAGS),
                   warning_flags=" ".join(f for f in STRICT_C_FLAGS[1:] if f != "-Werror"),
                   regenerate=regenerate_command(setup, "c", precision), record=record_line(setup, "c", precision),
                   gear_ratios=", ".join(c_literal(link.drive.i_p, real) for link in arm.links),
                   limits=_limits_view(setup, real),
                   params=_params_view(setup_entries(arm, setup.controller), real),
                   plant_params=_params_view(plant_entries(setup), real),
                   functions=[_function_view(e, real) for e in exports])
    context["extra_libraries"] = [dict(name=f"{arm.name}_sim", source=f"{arm.name}_sim.c",
                                       doc="the simulation plant (harness, campaigns; not for firmware): built "
                                           "when a target links it")] if any(e.simulation_only for e in exports) else []
    return context


def render(setup: Setup, exports: list[Export], precision: str = "double", context: dict | None = None) -> dict[str, str]:
    """File name -> contents of the C target, nothing written (``context``: ``c_context``'s, if made)."""
    context = c_context(setup, exports, precision) if context is None else context
    arm, env = setup.arm, environment()
    # the simulation plant in its own file and library target (built when linked): what firmware
    # compiles, NAME.c, holds the controller and the dynamics only
    firmware = [f for f in context["functions"] if not f["simulation_only"]]
    sim = [f for f in context["functions"] if f["simulation_only"]]
    files = {
        f"{arm.name}.h": env.get_template("model.in.h").render(context),
        f"{arm.name}.c": env.get_template("model.in.c").render(
            {**context, "functions": firmware, "helpers": file_helpers(firmware), "file": f"{arm.name}.c",
             "zeros_name": f"{arm.name}_zeros",
             "contents": f"the {arm.name} dynamics and controller (what firmware links)"}),
        "CMakeLists.txt": env.get_template("CMakeLists.in.txt").render(context),
    }
    if sim:
        files[f"{arm.name}_sim.c"] = env.get_template("model.in.c").render(
            {**context, "functions": sim, "helpers": file_helpers(sim), "file": f"{arm.name}_sim.c",
             "zeros_name": f"{arm.name}_sim_zeros",
             "contents": f"the simulation plant of {arm.name} (not for firmware; library {arm.name}_sim)"})
    return files


def render_units(setup: Setup, context: dict) -> dict[str, str]:
    """The build's translation units (``c_context``'s functions): FN.c per function FN, each with the
    static functions it calls, beside NAME.h; the same statements as NAME.c and NAME_sim.c, one file
    each so that a build compiles only what it links, side by side."""
    name, env = setup.arm.name, environment()
    files = {f"{name}.h": env.get_template("model.in.h").render(context)}
    for f in context["functions"]:
        files[f"{f['name']}.c"] = env.get_template("model.in.c").render(
            {**context, "functions": [f], "helpers": file_helpers([f]), "file": f"{f['name']}.c",
             "zeros_name": f"{f['name']}_zeros", "contents": f"{f['name']} alone (a translation unit of the build)"})
    return files


MANIFEST = ".uwcodegen-manifest"    # in a generated folder: the files generation wrote there, one a line
LEGACY = ("{name}_batch.c",)        # generated files of layouts before the manifest (uwcodegen <= 0.2)
GENERATED_MARK = "Generated by uwcodegen"


def manifest_text(names) -> str:
    """The manifest of a folder holding the files ``names``."""
    return "".join(f"{name}\n" for name in sorted(names))


def owned(out: Path) -> set[str]:
    """The files of ``out`` an earlier generation wrote: its manifest's, else (a folder of a version
    without one) the older layout's names whose text carries the generator's mark."""
    manifest = out / MANIFEST
    if manifest.is_file():
        return {line for line in manifest.read_text().splitlines() if line and "/" not in line and line != ".."}
    names = {pattern.format(name=h.stem) for h in out.glob("*.h") for pattern in LEGACY}
    return {n for n in names if (out / n).is_file() and GENERATED_MARK in (out / n).read_text(errors="replace")[:400]}


def write(files: dict[str, str], out: Path) -> list[Path]:
    """Write the files into ``out``, and the manifest that lists them; remove the files an earlier
    generation wrote there (``owned``) that this one does not, and nothing else (a folder holds one
    target's files: generating another target into it replaces them). Every file is
    rendered into a temporary sibling folder first, so a failure while writing leaves ``out``
    untouched; the moves into place are renames, one file at a time."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    files = {**files, MANIFEST: manifest_text(files)}
    with tempfile.TemporaryDirectory(dir=out.parent, prefix=f".{out.name}.") as tmp:
        for name, text in files.items():
            (Path(tmp) / name).write_text(text)
        out.mkdir(exist_ok=True)
        stale = owned(out) - set(files)
        written = []
        for name in files:
            shutil.move(str(Path(tmp) / name), out / name)   # same filesystem: a rename
            written += [out / name] if name != MANIFEST else []
        for name in sorted(stale):
            (out / name).unlink(missing_ok=True)
    return written
