"""``python -m codegen generate``: the C of an arm into a folder."""
from __future__ import annotations

from pathlib import Path

from ..description.settings import Setup
from ..export.catalog import all_exports
from ..export.render import render, write
from ..paths import UsageError


def default_folder(name: str, precision: str) -> str:
    """generated/<name> for double, generated/<name>_<precision> otherwise (relative to the cwd)."""
    return str(Path("generated") / (name if precision == "double" else f"{name}_{precision}"))


def generate(setup: Setup, out: str | Path | None, precision: str = "double") -> list[Path]:
    """Generate the C of an arm into ``out`` (default generated/<name>); returns the written files."""
    target = Path(out) if out else Path(default_folder(setup.arm.name, precision))
    if target.exists() and not target.is_dir():
        raise UsageError(f"--out {target}: exists and is not a folder; give a folder path")
    return write(render(setup, all_exports(setup), precision), target)
