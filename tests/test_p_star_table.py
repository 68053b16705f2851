"""load_from = "table": P* of the reference from a table made before the loop, controller_law each
period: the C harness against the Python loop bit for bit, and both against the online controller_step."""
from dataclasses import replace

import pytest

from codegen.description.load import default_setup
from codegen.simulation.closed_loop import RUNS, LoopFunctions, log_columns, simulate
from codegen.simulation.compare import first_difference
from codegen.simulation.harness import prepare_loop, run_harness
from codegen.simulation.harness_io import write_scenario

pytestmark = pytest.mark.filterwarnings("ignore:.*triangle inequality")

SHORT = dict(x_end=-0.2, duration=1.2)   # the first third of the paper's path, m and s


@pytest.fixture(scope="module")
def loop(tmp_path_factory):
    s = default_setup()
    s = replace(s, scenario=replace(s.scenario, **SHORT))
    return prepare_loop(replace(s, controller=replace(s.controller, load_from="table")), tmp_path_factory.mktemp("table"))


def test_table_loop_c_matches_python_and_online(loop):
    setup, run = loop.setup, RUNS[3]
    c_log = loop.run_c(run, "table")
    py_log = simulate(setup, loop.ref, run, LoopFunctions.of(setup))
    online = replace(setup, controller=replace(setup.controller, load_from="reference"))
    online_log = simulate(online, loop.ref, run, LoopFunctions.of(online))
    columns = log_columns(setup.arm.n)
    for other, what in ((py_log, "the Python loop with the table"), (online_log, "the online controller_step")):
        first = first_difference(c_log, other, columns, 0.0)
        assert first is None, (f"C harness with the P* table vs {what}: first difference at step {first[0]} "
                               f"in {first[1]}: {first[2]:.3e}")


def test_table_is_asked_for_in_the_scenario_and_timed_apart(loop):
    scenario = loop.folder / "pid.scenario"
    write_scenario(scenario, loop.setup, RUNS[0], loop.x0)
    assert "p_star_table = 1" in scenario.read_text()
    printed = run_harness(loop.exe, loop.ref_csv, scenario, loop.folder / "pid.csv")
    assert "P* table before the loop" in printed, printed
