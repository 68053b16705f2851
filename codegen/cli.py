"""Command line: ``python -m codegen generate|run|faults|bench|report``."""
from __future__ import annotations

import argparse
import subprocess
import sys
import warnings
from pathlib import Path

from .arm import DEFAULT_ARM, ArmFileError, load_arm

REPO = Path(__file__).resolve().parent.parent


class UsageError(Exception):
    """A bad command-line argument: the message names it and the fix."""


def _load(path: str | None):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore" if path is None else "default")
        return load_arm(Path(path) if path else DEFAULT_ARM)


def default_folder(name: str, precision: str) -> str:
    return name if precision == "double" else f"{name}_{precision}"


def generate(arm_file: str | None, out: str | None, precision: str = "double") -> list[Path]:
    """Generate the C of an arm into ``out`` (default generated/<name>); returns written files."""
    from .catalog import all_exports
    from .export import render, write
    arm = _load(arm_file)
    target = Path(out) if out else REPO / "generated" / default_folder(arm.name, precision)
    if target.exists() and not target.is_dir():
        raise UsageError(f"--out {target}: exists and is not a folder; give a folder path")
    return write(render(arm, all_exports(arm), precision), target)


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


def _cmd_generate(args) -> int:
    for path in generate(args.arm_file, args.out, args.precision):
        print(f"wrote {path}")
    return 0


def _cmd_run(args) -> int:
    from .run import main_job
    return main_job(args.arm_file, Path(args.results))


def _cmd_report(args) -> int:
    from .embedded import ToolMissing
    from .report import embedded_report, print_report
    try:
        report = embedded_report(_load(args.arm_file), Path(args.out), args.vectors, not args.no_analysis)
    except ToolMissing as exc:
        raise UsageError(str(exc)) from None
    print_report(report)
    print(f"wrote {args.out}")
    return 0


def _cmd_faults(args) -> int:
    from .fault_runs import run_faults
    from .faults import FAULT_CASES
    names = [c.name for c in FAULT_CASES]
    if args.only and args.only not in names:
        raise UsageError(f"--only {args.only}: unknown fault case; choose one of {', '.join(names)}")
    cases = tuple(c for c in FAULT_CASES if not args.only or c.name == args.only)
    summary = run_faults(_load(args.arm_file), Path(args.results), cases)
    bad = [k for k, v in summary["cases"].items() if not (v["within_bound"] and v["voltages_finite"])]
    print(f"wrote {args.results}/faults.json" + (f"; out of bound: {', '.join(bad)}" if bad else ""))
    return 1 if bad else 0


def _cmd_bench(args) -> int:
    from .bench import print_bench, run_bench
    result = run_bench(_load(args.arm_file), Path(args.out), args.quick)
    print_bench(result)
    print(f"wrote {args.out}")
    return 0


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m codegen", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)

    def command(name: str, help_text: str):
        c = sub.add_parser(name, help=help_text)
        c.add_argument("arm_file", nargs="?", help="arm description (TOML); default: built-in puma3")
        return c

    g = command("generate", "generate C for an arm file (default: the built-in PUMA arm)")
    g.add_argument("--out", help="output folder (default: generated/<arm name>[_float])")
    g.add_argument("--precision", choices=("double", "float"), default="double",
                   help="C real type; float uses single-precision literals and libm only")
    g.set_defaults(func=_cmd_generate)
    r = command("run", "generate, build, simulate the paper's scenarios, compare, plot")
    r.add_argument("--results", default="results", help="output folder (default: results)")
    r.set_defaults(func=_cmd_run)
    f = command("faults", "closed loop under sensor, payload, friction, saturation, delay faults")
    f.add_argument("--results", default="results", help="output folder (default: results)")
    f.add_argument("--only", help="run one fault case by name")
    f.set_defaults(func=_cmd_faults)
    b = command("bench", "per-call times, op counts, closed-loop speed, scaling")
    b.add_argument("--out", default="results/bench.json", help="output (default: results/bench.json)")
    b.add_argument("--quick", action="store_true", help="reduced setting (fewer repeats, small scaling grid)")
    b.set_defaults(func=_cmd_bench)
    e = command("report", "Cortex-M4F size, stack, ops, emulated run and static analysis")
    e.add_argument("--out", default="results/embedded.json", help="report file (default: results/embedded.json)")
    e.add_argument("--vectors", type=_positive_int, default=1000, help="recorded controller calls to compare")
    e.add_argument("--no-analysis", action="store_true", help="skip cppcheck/MISRA and gcc -fanalyzer")
    e.set_defaults(func=_cmd_report)
    return p


def main(argv=None) -> int:
    from .embedded import ToolMissing
    from .trajectory import TrajectoryError
    args = parser().parse_args(argv)
    try:
        return args.func(args)
    except (ArmFileError, UsageError, TrajectoryError, ToolMissing) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except (RuntimeError, subprocess.CalledProcessError) as exc:   # a build or a run that failed
        print(f"error: {exc}", file=sys.stderr)
        return 1
