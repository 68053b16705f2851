"""``python -m codegen check``: for a user's CI, is a committed generated folder what the arm file
generates, and does it compute what the model does? Exit 0 when every check passes, 1 when one
fails, 2 for bad usage or input. Each check passes, fails (with what to do) or is skipped (with why):

  stale     the folder regenerated with the options its header records (target, precision) into a
            temporary folder and compared file by file; a difference names the file, its first
            differing line and what changed (arm file, options, uwcodegen or CasADi version)
  numerics  the folder compiled with the user's compiler (CC, CFLAGS; the project's strict flags by
            default), every exported function against in-process CasADi on seeded inputs within
            the joint limits (export.verify); an ST folder: its blocks compiled by matiec against the C
  loop      (full) the C harness built against the folder against the Python reference loop, the
            four runs along the trajectory, bit for bit (a double C folder)
  m4f       (full) flash and stack of the firmware file on the Cortex-M4F against the budgets
  st        (full) the Structured Text of the arm compiled by matiec, every block against the folder's C

Nothing is written but the reports asked for (--junit, --json); everything else goes to a
temporary folder. It reuses what the other commands run: ``generate``, the harness and its
Python reference (``run``), the M4F build and the matiec driver (``report``).
"""
from __future__ import annotations

import ctypes
import shlex
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..description.settings import Setup
from ..embedded.costs import firmware_file_costs
from ..embedded.plc import compare_blocks, compile_st, find_matiec
from ..export.catalog import all_exports
from ..export.record import OPTIONS, TOOLS, read_record, record
from ..export.stale import compare_folders
from ..export.verify import FLOAT_ULP_BOUND, compare_function, compile_library, user_compiler
from ..paths import ToolMissing, UsageError
from ..progress import Progress
from ..simulation.c_vs_python import loop_difference, run_both
from ..simulation.closed_loop import RUNS
from ..simulation.harness import prepare_loop
from .generate import generate

SAMPLES = {"quick": 100, "full": 1000}     # seeded inputs per function
ST_TRIALS = {"quick": 200, "full": 1000}   # random inputs per PLC block
SEED = 0
# CMake build type of the loop's harness: none, so the compiler's default level (-O0) or CFLAGS, as the
# numerics build (export.verify.CHECK_OPT): the loop's values do not depend on it, its build time does
# (Release's -O3 on a 7-joint arm's 4 MB of generated C: tens of minutes of CPU)
LOOP_BUILD_TYPE = ""
PASS, FAIL, SKIP = "pass", "fail", "skip"
COMPILER_LINES = 12                 # lines of the compiler's output a failure shows


@dataclass
class Result:
    """One check's outcome: ``summary`` one line for the table; ``todo`` what to do (a failure) or
    why (a skip); ``details`` the long form (JUnit, JSON)."""
    check: str
    status: str
    summary: str
    todo: str = ""
    details: str = ""
    seconds: float = 0.0
    data: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Subject:
    """What is checked: the folder, what its header records, the options and the arm it is checked with."""
    folder: Path
    record: dict | None       # None: no header with a record
    setup: Setup
    target: str               # c | st
    precision: str            # double | float
    expected: dict            # options check was asked to expect (--target, --precision), possibly empty
    regenerate: str           # the command that writes the folder again


def regenerate_command(arm_args: list[str], target: str, precision: str, folder: Path) -> str:
    """The generate command that writes the folder again, with the arm arguments check was given."""
    words = [*arm_args, *(["--target", target] if target != "c" else []),
             *(["--precision", precision] if precision != "double" else []), "--out", str(folder)]
    return "python -m codegen generate " + shlex.join(words)


def subject(setup: Setup, folder: Path, arm_args: list[str], target: str | None, precision: str | None) -> Subject:
    """The folder's record and the options to check it with (the record's; a folder without one:
    ST when it holds a .st file, else C; double); UsageError for a folder that is not one or a
    record of another arm file than the one given."""
    if not folder.is_dir():
        raise UsageError(f"--generated {folder}: no such folder (generate it with: python -m codegen generate "
                         f"{' '.join(arm_args) + ' ' if arm_args else ''}--out {folder})")
    found = read_record(folder)
    rec = found[1] if found else None
    if rec is not None and not arm_args and rec["arm"] != Path(setup.arm.source).name:
        raise UsageError(f"--generated {folder}: generated from the arm file {rec['arm']}; give it: "
                         f"python -m codegen check {rec['arm']} --generated {folder}")
    if rec is not None and rec["target"] not in ("c", "st"):
        raise UsageError(f"--generated {folder}: its record names target {rec['target']!r}; check takes a C or a "
                         "Structured Text folder")
    guess = {"target": "st" if any(folder.glob("*.st")) else "c", "precision": "double"}
    expected = {k: v for k, v in (("target", target), ("precision", precision)) if v is not None}
    options = {k: expected.get(k, (rec or guess)[k]) for k in OPTIONS}
    return Subject(folder, rec, setup, options["target"], options["precision"], expected,
                   regenerate_command(arm_args, options["target"], options["precision"], folder))


def what_changed(s: Subject) -> list[tuple[str, str]]:
    """(short, long) reasons why a folder differs from what generation writes now, from its record."""
    if s.record is None:
        return [("no record", "the folder has no generation record (its header NAME.h or NAME.st is missing, or a "
                              "uwcodegen older than this check wrote it)")]
    now = record(s.setup, s.target, s.precision)
    causes = []
    if s.record["arm"] != now["arm"]:
        causes.append(("another arm file", f"another arm file: the folder was generated from {s.record['arm']}, "
                       f"check was given {now['arm']}"))
    if s.record["sha256"] != now["sha256"]:
        causes.append(("the arm file changed", f"the arm file changed: the folder was generated from {s.record['arm']} "
                       f"(sha256 {s.record['sha256'][:12]}...), {now['arm']} is now sha256 {now['sha256'][:12]}..."))
    causes += [(f"options changed (--{k})", f"options: the folder holds --{k} {s.record[k]} code, check expects "
                f"--{k} {s.expected[k]}") for k in OPTIONS if k in s.expected and s.expected[k] != s.record[k]]
    causes += [(f"{k} version changed", f"{k} version: the folder was generated by {k} {s.record[k]}, this is {k} "
                f"{now[k]}") for k in TOOLS if s.record[k] != now[k]]
    return causes


BY_KIND = {"differs": ("edited after generation", "the files were edited after generation: the record matches (same "
                       "arm file, options, uwcodegen and CasADi versions), the text does not"),
           "missing": ("a generated file is missing", "a generated file is missing (deleted, or not committed: see "
                       ".gitignore)"),
           "left over": ("an old file is left", "a file an earlier generation wrote is still there")}


def check_stale(s: Subject, tmp: Path, progress: Progress) -> Result:
    progress(f"stale: regenerating {s.target} {s.precision} into a temporary folder and comparing")
    fresh = tmp / "fresh" / s.folder.name
    generate(s.setup, fresh, s.precision, s.target)
    differences = compare_folders(fresh, s.folder)
    data = {"record": s.record, "differences": [vars(d) for d in differences]}
    if not differences:
        r = s.record
        return Result("stale", PASS, f"{len(list(fresh.iterdir()))} files as generated from {r['arm']} "
                      f"(sha256 {r['sha256'][:12]}), {r['target']} {r['precision']}, uwcodegen {r['uwcodegen']}, "
                      f"CasADi {r['casadi']}", data=data)
    changed = what_changed(s)
    kinds = [d.kind for d in differences]
    causes = changed or [BY_KIND[k] for k in BY_KIND if k in kinds]
    todo = f"regenerate with: {s.regenerate} and commit the folder"
    if s.record and any(s.record[k] != record(s.setup, s.target, s.precision)[k] for k in TOOLS):
        todo += (f"; or check it with the versions that generated it: pip install uwcodegen=={s.record['uwcodegen']} "
                 f"casadi=={s.record['casadi']}")
    if "differs" in kinds and not changed:
        todo += "; keep changes out of generated files (generation overwrites them)"
    more = f" (and {len(differences) - 1} more file{'s' if len(differences) > 2 else ''})" if len(differences) > 1 else ""
    summary = f"{differences[0].where()}{more}: {'; '.join(short for short, _ in causes)}"
    return Result("stale", FAIL, summary, todo, "\n".join([*(text for _, text in causes),
                                                            *(d.describe() for d in differences)]),
                  data={**data, "causes": [text for _, text in causes]})


def _library_sources(s: Subject, tmp: Path) -> list[Path]:
    """The C files of the folder that generation writes, as the fresh folder of ``check_stale`` lists
    them (else every .c of the folder): a user's own files beside them are left out."""
    fresh = tmp / "fresh" / s.folder.name
    names = {p.name for p in fresh.glob("*.c")} if fresh.is_dir() else {p.name for p in s.folder.glob("*.c")}
    return sorted(s.folder / n for n in names if (s.folder / n).is_file())


def check_numerics(s: Subject, level: str, tmp: Path, progress: Progress, required: set) -> Result:
    if s.target == "st":
        return check_st(s, level, tmp, progress, required, name="numerics")
    cc, flags = user_compiler(s.precision)
    progress(f"numerics: compiling the folder ({' '.join(cc + flags)})")
    build = compile_library(_library_sources(s, tmp), tmp / "lib" / f"lib{s.setup.arm.name}.so", flags, cc)
    command = " ".join(cc + flags)
    if build.library is None:
        lines = "\n".join(build.output.splitlines()[:COMPILER_LINES])
        return Result("numerics", FAIL, f"the folder does not compile with {command}",
                      "fix what the compiler says (a hand edit?), or regenerate (see stale)", lines,
                      data={"compiler": build.command, "output": build.output})
    dll = ctypes.CDLL(str(build.library))
    exports = all_exports(s.setup)
    functions = {e.function.name(): e.function for e in exports}
    samples = SAMPLES[level]
    progress(f"numerics: {len(exports)} functions x {samples} seeded inputs against CasADi")
    worst, mismatches = {}, []
    for k, e in enumerate(exports):
        name = e.function.name()
        if not hasattr(dll, f"{name}_eval"):
            mismatches.append(f"{name}: not in the folder's C (an older or another arm's folder: see stale)")
            continue
        worst[name], m = compare_function(dll, e, functions, s.setup, s.precision, samples, SEED + k)
        if m is not None:
            shown = ", ".join(f"{p}={_short(v)}" for p, v in m.inputs.items())
            mismatches.append(f"{m.function} output {m.output} at seeded input {m.sample} (seed {SEED + k}): |C - CasADi| "
                              f"= {m.difference:.3g} ({m.ulps:.3g} ulp, allowed {m.bound:g}); inputs {shown}")
    bound = "bit for bit" if s.precision == "double" else f"within {FLOAT_ULP_BOUND:g} ulp of float"
    data = {"compiler": build.command, "samples": samples, "seed": SEED, "worst_ulps": worst,
            "warnings": build.output, "bound_ulps": 0.0 if s.precision == "double" else FLOAT_ULP_BOUND}
    if mismatches:
        return Result("numerics", FAIL, mismatches[0][:160] + ("..." if len(mismatches[0]) > 160 else ""),
                      "the folder's C does not compute what the arm's model does: regenerate if stale failed; "
                      "else the compiler or its flags change the arithmetic (bit for bit holds at -std=c99 "
                      "without -ffast-math or FMA contraction; unset CFLAGS for the project's flags)",
                      "\n".join(mismatches), data=data)
    note = f"; the compiler warned: {build.output.splitlines()[0]}" if build.output else ""
    return Result("numerics", PASS, f"{len(exports)} functions x {samples} inputs within the joint limits: {bound} "
                  f"(worst {max(worst.values(), default=0):.3g} ulp; {command}){note}", data=data)


def _short(values) -> str:
    return "[" + ", ".join(f"{v:.6g}" for v in values[:6]) + (", ..." if len(values) > 6 else "") + "]"


def check_loop(s: Subject, trajectory, tmp: Path, progress: Progress) -> Result:
    if s.precision != "double":
        return Result("loop", SKIP, "a float folder", "C and Python are compared bit for bit in double; the float "
                      "loop's accuracy against double is the project's test (tests/test_embedded.py)")
    loop = prepare_loop(s.setup, tmp / "loop", progress, trajectory=trajectory, model=s.folder,
                        build_type=LOOP_BUILD_TYPE)
    c_logs, py_logs = run_both(loop, RUNS, progress)
    n, dt = s.setup.arm.n, s.setup.controller.control_period
    differ = {}
    for run in RUNS:
        d = loop_difference(n, c_logs[run.name], py_logs[run.name])
        if d is not None:
            row, column, size = d
            differ[run.name] = {"row": row, "t_s": float(c_logs[run.name][row, 0]), "column": column,
                                "difference": size}
    steps = len(next(iter(c_logs.values())))
    data = {"runs": [r.name for r in RUNS], "rows": steps, "differ": differ,
            "trajectory": str(trajectory) if trajectory else "the paper's path"}
    if differ:
        text = [f"{name}: first at row {d['row']} (t = {d['t_s']:.6g} s), column {d['column']}, by {d['difference']:.3g}"
                for name, d in differ.items()]
        return Result("loop", FAIL, f"C and Python differ in {', '.join(differ)}: {text[0]}",
                      "the harness built against the folder does not reproduce the Python reference: regenerate "
                      "if stale or numerics failed; else the compiler or CFLAGS change the loop's arithmetic",
                      "\n".join(text), data=data)
    return Result("loop", PASS, f"{len(RUNS)} runs x {steps} logged periods ({dt:g} s) along "
                  f"{data['trajectory']}: C == Python bit for bit", data=data)


def check_m4f(s: Subject, tmp: Path, progress: Progress, required: set, budgets: dict) -> Result:
    progress("m4f: compiling the firmware file for the Cortex-M4F")
    functions = [e.function.name() for e in all_exports(s.setup) if not e.simulation_only]
    try:
        costs = firmware_file_costs(s.folder, s.setup.arm.name, s.precision, functions, tmp / "m4f")
    except ToolMissing as exc:
        status = FAIL if "m4f" in required or budgets else SKIP
        why = "required (--require m4f or a budget given)" if status == FAIL else "skipped"
        return Result("m4f", status, f"{why}: {exc}", f"install the ARM cross compiler: {exc}")
    over = [f"{what} {costs[key]} B > budget {budgets[key]} B" for key, what in
            (("flash_bytes", "flash"), ("stack_bytes", "stack")) if budgets.get(key) is not None
            and costs[key] > budgets[key]]
    shown = ", ".join(f"{what} {costs[key]} B" + (f" (budget {budgets[key]} B)" if budgets.get(key) else "")
                      for key, what in (("flash_bytes", "flash"), ("stack_bytes", "stack")))
    data = {**costs, "budgets": budgets}
    worst = max(costs["stack_bytes_by_function"], key=costs["stack_bytes_by_function"].get, default="")
    if over:
        return Result("m4f", FAIL, "; ".join(over), "the firmware file exceeds its budget on the Cortex-M4F: generate "
                      "in float (--precision float), make coefficients constants instead of runtime inputs, or raise "
                      f"the budget (deepest stack: {worst})", shown, data=data)
    return Result("m4f", PASS, f"{shown}; {s.setup.arm.name}.c, -O2, deepest stack {worst}", data=data)


def check_st(s: Subject, level: str, tmp: Path, progress: Progress, required: set, name: str = "st") -> Result:
    try:
        matiec = find_matiec()
    except ToolMissing as exc:
        status = FAIL if "st" in required else SKIP
        return Result(name, status, f"{'required (--require st)' if status == FAIL else 'skipped'}: matiec not found",
                      str(exc))
    progress(f"{name}: Structured Text compiled by matiec, every block against the C")
    folder = tmp / "plc"
    build = compile_st(s.setup, folder, s.precision, matiec=matiec,
                       **({"st_dir": s.folder} if s.target == "st" else {"c_dir": s.folder}))
    trials = ST_TRIALS[level]
    blocks = compare_blocks(build, folder, trials)
    bad = {b: r for b, r in blocks.items() if r["agree"] < r["trials"]}
    bound = "bit for bit (LREAL)" if s.precision == "double" else "within the REAL tolerance"
    other = "the generated C" if s.target == "st" else "the folder's C"
    data = {"blocks": blocks, "trials": trials}
    if bad:
        text = [f"{b}: {r['trials'] - r['agree']} of {r['trials']} inputs differ, worst relative {r['worst_relative']:.3g}"
                for b, r in bad.items()]
        return Result(name, FAIL, text[0], f"the ST blocks do not compute what {other} does: regenerate (see stale)",
                      "\n".join(text), data=data)
    return Result(name, PASS, f"{len(blocks)} blocks x {trials} inputs: ST (matiec) == {other}, {bound}", data=data)


def run_checks(s: Subject, level: str, trajectory, required: set, budgets: dict, progress: Progress) -> list[Result]:
    """Every check of the level, in order; each timed."""
    steps = [("stale", lambda tmp: check_stale(s, tmp, progress)),
             ("numerics", lambda tmp: check_numerics(s, level, tmp, progress, required))]
    if level == "full" and s.target == "c":
        steps += [("loop", lambda tmp: check_loop(s, trajectory, tmp, progress)),
                  ("m4f", lambda tmp: check_m4f(s, tmp, progress, required, budgets)),
                  ("st", lambda tmp: check_st(s, level, tmp, progress, required))]
    results = []
    with tempfile.TemporaryDirectory(prefix="uwcodegen-check-") as t:
        for name, step in steps:
            start = time.monotonic()
            try:
                result = step(Path(t))
            except (RuntimeError, OSError) as exc:      # a build or a run that failed: this check fails
                result = Result(name, FAIL, str(exc).splitlines()[0][:160], "see the details", str(exc))
            result.seconds = round(time.monotonic() - start, 1)
            results.append(result)
    return results
