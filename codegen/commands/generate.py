"""``python -m codegen generate``: the C of an arm into a folder."""
from __future__ import annotations

from pathlib import Path

from ..description.settings import Setup
from ..export.catalog import all_exports
from ..export.render import render, render_st, write
from ..paths import UsageError

TARGETS = {"c": render, "st": render_st}    # C99 for a microcontroller, Structured Text for a PLC


def default_folder(name: str, precision: str, target: str = "c") -> str:
    """generated/<name>[_st][_float] (relative to the current folder)."""
    parts = [name] + (["st"] if target == "st" else []) + ([precision] if precision != "double" else [])
    return str(Path("generated") / "_".join(parts))


def generate(setup: Setup, out: str | Path | None, precision: str = "double", target: str = "c") -> list[Path]:
    """Generate an arm's code for a target into ``out`` (default: ``default_folder``); returns the
    written files. Nothing is written when rendering fails."""
    folder = Path(out) if out else Path(default_folder(setup.arm.name, precision, target))
    if folder.exists() and not folder.is_dir():
        raise UsageError(f"--out {folder}: exists and is not a folder; give a folder path")
    return write(TARGETS[target](setup, all_exports(setup), precision), folder)
