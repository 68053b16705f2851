"""Where the package's resources live, and the error types every stage may raise.

Nothing here imports another module of the package, so any room can use it. In a checkout the
C sources and templates sit beside the package (``templates/``, ``c_harness/``, ...); in an
installed wheel they are inside it (``codegen/templates/``, ...): ``resource`` finds either.
"""
from __future__ import annotations

from pathlib import Path

PACKAGE = Path(__file__).resolve().parent


def resource(name: str) -> Path:
    """A folder of non-Python sources shipped with the package (templates, C harness, firmware)."""
    for candidate in (PACKAGE / name, PACKAGE.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"uwcodegen is installed without its '{name}' folder: reinstall the package")


TEMPLATES = resource("templates")
C_HARNESS = resource("c_harness")
FIRMWARE = resource("firmware") / "m4f"
BENCH_SOURCES = resource("bench")
DEFAULT_ARM = PACKAGE / "description" / "arms" / "puma3.toml"


class UsageError(Exception):
    """A bad command-line argument or request: the message names it and the fix."""


class ToolMissing(RuntimeError):
    """An external tool (compiler, emulator, analyser) is not installed."""
