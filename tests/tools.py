"""Shared test helpers: the checkout's root, and optional external tools (skipped on a developer
machine without them; in CI such a skip fails, see conftest.CI_PROVIDES)."""
import shutil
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
