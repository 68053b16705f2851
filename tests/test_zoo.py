"""The derived settings on the zoo's fast subset (bench/zoo.py, docs/new-arm.md "The zoo"): arms of
example-robot-data and the project's examples in water, a seeded joint trajectory inside each arm's
limits, every controller setting derived. With them, SACD + observers may be at most 10 % worse than
SACD alone, and extended SACD + observers must be no worse than SACD alone and 3 x better than PID."""
import importlib.util
import sys
import tempfile
from pathlib import Path

import pytest

from tools import REPO

pytest.importorskip("yourdfpy")
_spec = importlib.util.spec_from_file_location("zoo", REPO / "bench" / "zoo.py")
zoo = sys.modules.setdefault("zoo", importlib.util.module_from_spec(_spec))   # dataclasses look it up there
_spec.loader.exec_module(zoo)
FAST = [a for a in zoo.ARMS if a.fast]


@pytest.mark.parametrize("arm", FAST, ids=[a.name for a in FAST])
def test_the_derived_settings_meet_the_three_criteria(arm):
    if not arm.arm_file and zoo.robots_dir() is None:
        pytest.skip("example-robot-data is not installed")
    with tempfile.TemporaryDirectory() as tmp:
        result = zoo.measure(arm, Path(tmp))
    assert "refused" not in result, f"{arm.name}: {result.get('refused')}"
    m = {k: result["runs"][k]["max_mm"] for k in zoo.RUN_NAMES}
    assert all(v is not None for v in m.values()), f"{arm.name}: a run diverged: {m}"
    where = f"{arm.name}, derived {result['derived']}, max mm {m}"
    assert m["sacd_observer"] <= zoo.OBSERVER_SLACK * m["sacd"], \
        f"{where}: SACD + observers {m['sacd_observer']:.3f} is {m['sacd_observer'] / m['sacd']:.2f} x SACD alone"
    assert m["extended_observer"] <= m["sacd"], \
        f"{where}: extended + observers {m['extended_observer']:.3f} is worse than SACD alone {m['sacd']:.3f}"
    assert m["extended_observer"] * zoo.EXTENDED_GAIN <= m["pid"], \
        f"{where}: extended + observers {m['extended_observer']:.3f} is only {m['pid'] / m['extended_observer']:.2f} x " \
        f"better than PID {m['pid']:.3f}"
