"""Features together: arms (2-7 joints, revolute and prismatic, both DH conventions, TOML and URDF)
drawn with every option they meet (runtime fluid / drive / controller parameters, paper or Kirchhoff
added mass, drag method, joint limits or none, a [vehicle] or none, float or double, C or ST, the
controller given, partly given or derived), and the product's answer checked: ``generate`` writes
finite code that compiles strictly (C: gcc STRICT_C_FLAGS, and SINGLE_C_FLAGS in float; ST: matiec
where installed) and a short ``run`` has C = Python bit for bit in every run, or the combination is
refused with exit status 2 and a message naming the field.

Used by tests/test_features.py (hypothesis, a bounded derandomized share in CI) and
bench/features.py (the long run, its statistics in docs/figures/features.json).
"""
from __future__ import annotations

import contextlib
import io
import json
import math
import re
import subprocess
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from hypothesis import strategies as st

from codegen.tools import SINGLE_C_FLAGS, STRICT_C_FLAGS

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
RUNTIME_GROUPS = ("fluid", "drive", "controller")
RUN_SECONDS = 0.5        # s, the short run's trajectory (the scenario's settle is 0.3 s)
MOVE = 0.15              # rad | m / 3, the largest joint move of the short trajectory (a third for prismatic)
FIELD = re.compile(r"field '[^']+'|\[[a-z_.]+\]|'[a-z_]+\.[a-z_]+'")   # a message naming the field


@dataclass(frozen=True)
class Case:
    """One drawn combination (``seed`` draws the arm's numbers)."""
    joints: tuple[str, ...]          # "revolute" | "prismatic" per joint
    convention: str                  # DH convention of a TOML arm ("standard" | "modified")
    fmt: str                         # "toml" | "urdf"
    medium: str                      # "water" | "none"
    runtime: tuple[str, ...]         # [parameters] runtime groups
    added_mass: str                  # "paper" | "kirchhoff"
    drag: str                        # "closed_form" | "slices"
    limits: bool
    vehicle: bool
    precision: str                   # "double" | "float"
    target: str                      # "c" | "st"
    controller: str                  # "derived" | "partial" | "given"
    seed: int
    load_from: str = "reference"     # [controller] load_from: "reference" | "measured" | "table"
    pid_angle: str = "output"        # [controller] pid_angle: "output" | "motor"
    adapt: bool = False              # [controller] adapt (online identification of the runtime entries)
    jitter: str = "none"             # the short run's delay fault: "none", or [scenario] jitter_step "split" | "mean"

    def label(self) -> str:
        d = asdict(self)
        d["joints"] = "".join(j[0] for j in self.joints)
        return json.dumps(d, sort_keys=True)


@st.composite
def cases(draw, max_joints: int = 7) -> Case:
    n = draw(st.integers(2, max_joints))
    return Case(
        joints=tuple(draw(st.lists(st.sampled_from(("revolute", "prismatic")), min_size=n, max_size=n))),
        convention=draw(st.sampled_from(("standard", "modified"))),
        fmt=draw(st.sampled_from(("toml", "urdf"))),
        medium=draw(st.sampled_from(("water", "water", "none"))),
        runtime=tuple(g for g in RUNTIME_GROUPS if draw(st.booleans())),
        added_mass=draw(st.sampled_from(("paper", "kirchhoff"))),
        drag=draw(st.sampled_from(("closed_form", "slices"))),
        limits=draw(st.booleans()),
        vehicle=draw(st.booleans()),
        precision=draw(st.sampled_from(("double", "float"))),
        target=draw(st.sampled_from(("c", "st"))),
        controller=draw(st.sampled_from(("derived", "partial", "given"))),
        seed=draw(st.integers(0, 2 ** 31 - 1)),
        load_from=draw(st.sampled_from(("reference", "measured", "table"))),
        pid_angle=draw(st.sampled_from(("output", "motor"))),
        adapt=draw(st.booleans()),
        jitter=draw(st.sampled_from(("none", "split", "mean"))),
    )


# -- the files of a case ----------------------------------------------------------------------

def _vec(v) -> str:
    return "[" + ", ".join(repr(float(x)) for x in v) + "]"


def _inertia(rng) -> list[float]:
    a, b = rng.uniform(0.002, 0.03, 2)
    return [float(a), float(b), float(rng.uniform(abs(a - b) + 1e-4, a + b))]     # triangle inequality


def _links(case: Case, rng) -> list[dict]:
    out = []
    for joint in case.joints:
        length = float(rng.uniform(0.1, 0.35))
        out.append({"joint": joint, "d": float(rng.uniform(0.0, 0.2)), "a": float(rng.uniform(0.0, 0.3)),
                    "alpha": float(rng.choice([-math.pi / 2, 0.0, math.pi / 2]) + rng.uniform(-0.2, 0.2)),
                    "theta": float(rng.uniform(-0.5, 0.5)), "mass": float(rng.uniform(0.3, 3.0)),
                    "com": rng.uniform(-0.05, 0.05, 3).tolist(), "inertia": _inertia(rng),
                    "radius": float(rng.uniform(0.02, 0.06)), "length": length,
                    "axis": (rng.normal(size=3) / 1.0).tolist(), "limit": (-0.6, 0.6) if joint == "revolute"
                    else (-0.2, 0.2)})
    return out


def _shared(case: Case) -> str:
    """The sections an arm file and a sidecar share."""
    text = f'drag_method = "{case.drag}"\nslices = 4\n'
    text += f'[fluid]\nmedium = "{case.medium}"\n'
    if case.medium != "none":
        text += f'added_mass_model = "{case.added_mass}"\n'
    if case.runtime:
        text += "[parameters]\nruntime = [" + ", ".join(f'"{g}"' for g in case.runtime) + "]\n"
    text += f'[controller]\nload_from = "{case.load_from}"\npid_angle = "{case.pid_angle}"\n'
    if case.adapt:
        text += "adapt = true\n"
    motor = 1.0 / 100.0 if case.pid_angle == "motor" else 1.0      # the same loop gain at the paper's i_p
    if case.controller == "given":
        text += (f"k_obs = 30.0\ng_star = 2000.0\ntau_filter = 0.02\nk_p = {20.0 * motor!r}\nk_i = {0.02 * motor!r}\n"
                 f"k_d = {0.8 * motor!r}\n")
    elif case.controller == "partial":
        text += f"k_p = {20.0 * motor!r}\n"
    if case.jitter != "none":
        text += f'[scenario]\njitter_step = "{case.jitter}"\n'
    return text


def _vehicle() -> str:
    text = (EXAMPLES / "vehicles" / "puma3_hang.toml").read_text()
    return "\n" + text[text.index("[vehicle]"):]


def arm_toml(case: Case, links: list[dict]) -> str:
    text = f'name = "feat"\nconvention = "{case.convention}"\ntool = [0.0, 0.0, 0.1]\n' + _shared(case)
    for link in links:
        text += "[[link]]\n" + "".join(f"{k} = {_vec(v) if isinstance(v, list) else repr(v)}\n"
                                       for k, v in link.items() if k not in ("joint", "limit"))
        text += f'joint = "{link["joint"]}"\n'
        if case.limits:
            text += f"limit = {{lower = {link['limit'][0]}, upper = {link['limit'][1]}, velocity = 5.0}}\n"
    return text + (_vehicle() if case.vehicle else "")


def urdf_files(case: Case, links: list[dict]) -> tuple[str, str]:
    """A URDF of the same kind of arm (joint origins from the DH numbers as xyz / rpy, axes along z)
    and its sidecar."""
    parts = ['<?xml version="1.0"?>\n<robot name="feat">\n<link name="base"/>\n']
    for i, link in enumerate(links):
        c, inertia = link["com"], link["inertia"]
        parts.append(f'<link name="l{i}"><inertial><origin xyz="{c[0]} {c[1]} {c[2]}"/><mass value="{link["mass"]}"/>'
                     f'<inertia ixx="{inertia[0]}" ixy="0" ixz="0" iyy="{inertia[1]}" iyz="0" izz="{inertia[2]}"/>'
                     f'</inertial><collision><origin xyz="0 0 {link["length"] / 2}"/><geometry><cylinder '
                     f'radius="{link["radius"]}" length="{link["length"]}"/></geometry></collision></link>\n')
        kind = "prismatic" if link["joint"] == "prismatic" else "revolute"
        lo, hi = link["limit"] if case.limits else (-3.0, 3.0)
        limit = f'<limit lower="{lo}" upper="{hi}" effort="100" velocity="5"/>' if case.limits or kind == "prismatic" \
            else ""
        kind = kind if case.limits or kind == "prismatic" else "continuous"
        parts.append(f'<joint name="j{i}" type="{kind}"><parent link="{"base" if i == 0 else f"l{i - 1}"}"/>'
                     f'<child link="l{i}"/><origin xyz="{link["a"]} 0 {link["d"]}" rpy="{link["alpha"]} 0 '
                     f'{link["theta"]}"/><axis xyz="0 0 1"/>{limit}</joint>\n')
    parts.append('<link name="tool"/><joint name="tool_joint" type="fixed"><parent link="l{}"/><child link="tool"/>'
                 '<origin xyz="0 0 0.1"/></joint>\n</robot>\n'.format(len(links) - 1))
    sidecar = 'name = "feat"\n' + _shared(case) + (_vehicle() if case.vehicle else "")
    return "".join(parts), sidecar


def trajectory(case: Case, rng) -> str:
    """A short joint trajectory inside the limits: rest, a move, rest."""
    scale = np.array([MOVE if j == "revolute" else MOVE / 3 for j in case.joints])
    q1 = rng.uniform(-1.0, 1.0, len(case.joints)) * scale
    rows = [[0.0] + [0.0] * len(case.joints), [RUN_SECONDS] + q1.round(6).tolist()]
    return 'kind = "joint"\nwaypoints = ' + json.dumps(rows) + "\n"


def write_case(case: Case, folder: Path) -> tuple[list[str], Path]:
    """The case's files in ``folder``: (the arm arguments of a command, the trajectory file)."""
    rng = np.random.default_rng(case.seed)
    links = _links(case, rng)
    move = folder / "move.toml"
    move.write_text(trajectory(case, rng))
    if case.fmt == "toml":
        (folder / "feat.toml").write_text(arm_toml(case, links))
        return [str(folder / "feat.toml")], move
    urdf, sidecar = urdf_files(case, links)
    (folder / "feat.urdf").write_text(urdf)
    (folder / "feat.hydro.toml").write_text(sidecar)
    return [str(folder / "feat.urdf"), "--hydro", str(folder / "feat.hydro.toml")], move


# -- the check --------------------------------------------------------------------------------

def cli(argv: list[str]) -> tuple[int, str, str]:
    """``python -m codegen`` in-process: (exit status, stdout, stderr)."""
    from codegen.commands.cli import main
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:           # argparse
            code = exc.code if isinstance(exc.code, int) else 2
    return code, out.getvalue(), err.getvalue()


def compile_strictly(folder: Path, precision: str) -> None:
    """Every generated C source compiled alone with the strict flag set (and the single-precision
    warnings in float); no output, no warning. Unoptimised: the warnings are the front end's (an
    optimised build of these files takes five times as long; the harness is built the same way)."""
    flags = [*STRICT_C_FLAGS, *(SINGLE_C_FLAGS if precision == "float" else ()), "-O0", "-c"]
    for source in sorted(folder.glob("*.c")):
        proc = subprocess.run(["gcc", *flags, "-o", str(source.with_suffix(".o")), str(source)],
                              capture_output=True, text=True)
        assert proc.returncode == 0 and not proc.stderr.strip(), f"gcc {' '.join(flags)} {source.name}:\n{proc.stderr[:2000]}"


def compile_st(folder: Path) -> bool:
    """The generated Structured Text through matiec's iec2c (False: matiec is not installed)."""
    from codegen.embedded.plc import find_matiec
    from codegen.paths import ToolMissing
    try:
        matiec = find_matiec()
    except ToolMissing:
        return False
    out = folder / "iec"
    out.mkdir(exist_ok=True)
    for source in sorted(folder.glob("*.st")):
        proc = subprocess.run([matiec.iec2c, "-I", matiec.lib, "-T", str(out), str(source)], capture_output=True,
                              text=True)
        assert proc.returncode == 0, f"iec2c {source.name}:\n{(proc.stdout + proc.stderr)[-2000:]}"
    return True


def check(case: Case, folder: Path, runs=None) -> dict:
    """Generate, compile, run; returns the outcome (``refused`` with its message, or ``accepted`` with
    the CPU seconds of each stage). AssertionError: a defect (the message says which).

    The short run is the main job's: the arm loaded as ``run`` loads it (settings derived along the
    trajectory, limits checked), its double-precision C built into the C harness (the generated
    CMake's warning set plus -Werror, unoptimised, which changes no bit), every run of the paper in C
    and in Python, compared whole."""
    folder.mkdir(parents=True, exist_ok=True)
    arm_args, move = write_case(case, folder)
    clock = _Clock()
    gen = folder / "gen"
    code, out, err = cli(["generate", *arm_args, "--out", str(gen), "--target", case.target,
                          "--precision", case.precision])
    if code == 2:
        refusal(case, err)
        assert not gen.exists(), f"{case.label()}: refused, but {gen} was written"
        return {"outcome": "refused", "message": _message(err)}
    assert code == 0, f"{case.label()}: generate exited {code}:\n{err[-3000:]}"
    times = {"generate": clock()}
    if case.target == "st":
        if compile_st(gen):
            times["matiec"] = clock()
    else:
        compile_strictly(gen, case.precision)
        times["compile"] = clock()
    times.update(short_run(case.label(), arm_args, move, gen, folder, runs, clock, case.jitter != "none"))
    return {"outcome": "accepted", "seconds": {k: round(v, 2) for k, v in times.items()}}


def short_run(label: str, arm_args: list[str], move: Path, gen: Path, folder: Path, runs, clock,
              late: bool = False) -> dict:
    from codegen.commands.cli import load
    from codegen.export.catalog import all_exports
    from codegen.export.finite import check_finite
    from codegen.export.render import render, write
    from codegen.simulation.closed_loop import RUNS, LoopFunctions, initial_plant_state, log_columns, simulate
    from codegen.simulation.compare import first_difference
    from codegen.simulation.faults import NONE, Faults
    from codegen.simulation.harness import Loop, build_harness
    from codegen.simulation.harness_io import read_reference, write_reference
    from codegen.simulation.trajectory import reference
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        setup = load(arm_args[0], arm_args[2] if len(arm_args) > 2 else None, str(move), limits=True)
    exports = all_exports(setup)           # the run's settings: derived along its trajectory, not generate's
    check_finite(setup, exports)
    model = folder / "model"
    write(render(setup, exports), model)
    exe = build_harness(model, setup.arm.name, folder / "build", flags="-Werror", build_type="Debug")
    times = {"build": clock()}
    ref_csv = folder / "reference.csv"
    write_reference(ref_csv, setup.arm, reference(setup, move))
    ref = read_reference(ref_csv)
    loop = Loop(setup, folder, exe, ref_csv, ref, initial_plant_state(setup, ref))
    fns = LoopFunctions.of(setup)
    for run in RUNS if runs is None else [r for r in RUNS if r.name in runs]:
        faults = Faults(seed=5, jitter=0.5) if late else NONE     # the arm file's jitter_step integrates it
        c_log, py_log = loop.run_c(run, run.name, faults), simulate(setup, ref, run, fns, faults=faults)
        assert np.isfinite(py_log).all(), f"{label}: run {run.name}: the Python loop is not finite"
        first = first_difference(c_log, py_log, log_columns(setup.arm.n), 0.0)
        assert first is None, (f"{label}: run {run.name}: C differs from Python first at period {first[0]}, "
                               f"column {first[1]}, by {first[2]:.3e}")
    times["run"] = clock()
    return times


class _Clock:
    """CPU seconds of this process and its children since the last call (the machine is shared)."""

    def __init__(self):
        self.last = self._now()

    @staticmethod
    def _now() -> float:
        import resource
        own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
        return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime

    def __call__(self) -> float:
        now = self._now()
        spent, self.last = now - self.last, now
        return spent


def refusal(case: Case, err: str) -> None:
    """A refusal as the commands give it: 'error:' and the file's errors together (one per line, each
    naming its file and field), no traceback."""
    lines = [l for l in err.strip().splitlines() if not l.startswith("warning:")]
    assert lines and lines[0].startswith("error: ") and "Traceback" not in err, \
        f"{case.label()}: a refusal that is not an 'error:' message:\n{err}"
    assert FIELD.search(err), f"{case.label()}: refused without naming the field:\n{err}"


def _message(err: str) -> str:
    """The refusal's first error with the file paths and the values cut, to count refusals by kind."""
    lines = [l for l in err.strip().splitlines() if not l.startswith("warning:")]
    first = lines[1] if re.match(r"error: \d+ errors:$", lines[0]) and len(lines) > 1 else lines[0]
    first = re.sub(r"^error: ", "", first)
    first = re.sub(r"/\S+?:", "FILE:", first)
    return re.sub(r", got .*", "", first)[:200]
