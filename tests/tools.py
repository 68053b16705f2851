"""Shared test helpers: the checkout's root, and optional external tools (skipped on a developer
machine without them, required in CI)."""
import os
import shutil
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


def require_tools(*tools):
    missing = [t for t in tools if shutil.which(t) is None]
    if not missing:
        return
    if os.environ.get("CI"):
        pytest.fail(f"CI must run this test, but {', '.join(missing)} is not installed (see .ci/run)")
    pytest.skip(f"not installed: {', '.join(missing)}")
