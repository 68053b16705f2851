"""Features together (issue 30): a property-based test over arms x options (tests/feature_cases.py):
``generate`` gives finite code that compiles strictly and a short ``run`` has C = Python bit for bit,
or the combination is refused by one message naming the field. Derandomized (the same draws every
run) and bounded to EXAMPLES draws for its CI share; bench/features.py draws many more."""
import tempfile
from pathlib import Path

import pytest

hypothesis = pytest.importorskip("hypothesis")
pytest.importorskip("yourdfpy")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis.configuration import set_hypothesis_home_dir  # noqa: E402

from feature_cases import cases, check  # noqa: E402
from tools import require_tools  # noqa: E402

EXAMPLES = 8             # draws in CI: about 50 s of CPU (2-core runner, one xdist worker; a 12th draw of 7 joints took 2 min)
set_hypothesis_home_dir(tempfile.mkdtemp(prefix="uw-hypothesis-"))   # its notes (patches) stay out of the checkout


@settings(max_examples=EXAMPLES, derandomize=True, deadline=None, database=None, print_blob=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(case=cases())
def test_every_combination_generates_compiles_and_runs_c_equal_python_or_is_refused_by_field(case):
    require_tools("gcc", "cmake")
    with tempfile.TemporaryDirectory() as tmp:
        outcome = check(case, Path(tmp))
    hypothesis.event(outcome["outcome"] if outcome["outcome"] == "accepted" else f"refused: {outcome['message'][:80]}")
