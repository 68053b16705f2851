"""Command line: ``python -m codegen generate|run``."""
from __future__ import annotations

import argparse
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


def generate(arm_file: str | None, out: str | None, precision: str = "double") -> list[Path]:
    """Generate the C of an arm into ``out`` (default generated/<name>); returns written files."""
    from .catalog import all_exports
    from .export import render, write
    arm = _load(arm_file)
    target = Path(out) if out else REPO / "generated" / arm.name
    if target.exists() and not target.is_dir():
        raise UsageError(f"--out {target}: exists and is not a folder; give a folder path")
    return write(render(arm, all_exports(arm), precision), target)


def _cmd_generate(args) -> int:
    for path in generate(args.arm_file, args.out, args.precision):
        print(f"wrote {path}")
    return 0


def _cmd_run(args) -> int:
    from .run import main_job
    return main_job(args.arm_file, Path(args.results))


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m codegen", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    g = sub.add_parser("generate", help="generate C for an arm file (default: the built-in PUMA arm)")
    g.add_argument("arm_file", nargs="?", help="arm description (TOML); default: built-in puma3")
    g.add_argument("--out", help="output folder (default: generated/<arm name>)")
    g.add_argument("--precision", choices=("double",), default="double", help="C real type")
    g.set_defaults(func=_cmd_generate)
    r = sub.add_parser("run", help="generate, build, simulate the paper's scenarios, compare, plot")
    r.add_argument("arm_file", nargs="?", help="arm description (TOML); default: built-in puma3")
    r.add_argument("--results", default="results", help="output folder (default: results)")
    r.set_defaults(func=_cmd_run)
    return p


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.func(args)
    except (ArmFileError, UsageError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
