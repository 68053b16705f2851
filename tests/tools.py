"""Optional external tools: skipped on a developer machine without them, required in CI."""
import os
import shutil

import pytest


def require_tools(*tools):
    missing = [t for t in tools if shutil.which(t) is None]
    if not missing:
        return
    if os.environ.get("CI"):
        pytest.fail(f"CI must run this test, but {', '.join(missing)} is not installed (see .ci/run)")
    pytest.skip(f"not installed: {', '.join(missing)}")
