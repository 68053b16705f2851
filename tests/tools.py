"""Shared test helpers: the checkout's root, and optional external tools (skipped on a developer
machine without them; in CI such a skip fails, see conftest.CI_PROVIDES)."""
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


def require_tools(*tools):
    missing = [t for t in tools if shutil.which(t) is None]
    if missing:
        pytest.skip(f"not installed: {', '.join(missing)}")


def require_matiec():
    """matiec (iec2c) for the PLC tests: CI builds it (.ci/run); elsewhere the test is skipped with
    the way to get it (a failure in CI, see conftest.py)."""
    from codegen.embedded.plc import find_matiec
    from codegen.paths import ToolMissing
    try:
        return find_matiec()
    except ToolMissing as exc:
        how = "build it with: export UW_MATIEC=$(bash third_party/matiec/build.sh)"
        pytest.skip(f"matiec: {exc}; {how}")


def clean_copy(dest: Path) -> Path:
    """What a fresh clone has: the files git tracks plus new ones it does not ignore."""
    listed = subprocess.run(["git", "-C", str(REPO), "ls-files", "--cached", "--others", "--exclude-standard"],
                            capture_output=True, text=True)
    if listed.returncode != 0:
        pytest.skip("not a git checkout")
    for name in listed.stdout.splitlines():
        src = REPO / name
        if src.is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / name)
    return dest
