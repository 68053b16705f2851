"""``jitter_step = "mean"``: a late command integrated as one plant step with the period's mean voltage
(campaigns' and tuning's default) instead of two steps, the late part and the rest ("split", ``run``'s
default). C against Python bit for bit; against "split" within the stated JITTER_MEAN_TOL_MM on the
robustness campaign's draws; the same numbers as "split" without jitter; the spec's choice (else the
arm file's) reaches the runs and the manifest, and a resume refuses runs of the other step."""
from dataclasses import replace

import numpy as np
import pytest

import codegen
from codegen.campaign import engine, library
from codegen.campaign.spec import (JITTER_MEAN_TOL_MM, JITTER_STEP, mode_run, read_spec, runtime_values,
                                   scenario_values, spec_setup)
from codegen.description.schema import ArmFileError
from codegen.simulation.closed_loop import RUNS, LoopFunctions, log_columns, simulate
from codegen.simulation.compare import first_difference
from codegen.simulation.faults import Faults
from codegen.simulation.harness import prepare_loop, run_harness
from codegen.simulation.harness_io import read_log, write_reference, write_scenario
from codegen.simulation.trajectory import Reference
from tools import REPO, require_tools

ROBUSTNESS = REPO / "examples" / "campaigns" / "puma3_robustness.toml"
DRAWS = 8                   # of the robustness spec, in its four modes: 32 runs
SHORT_ROWS = 4001           # 0.4 s of the paper's path for the Python loop (payload grasped at 0.2 s)
LATE = Faults(seed=7, jitter=0.5, noise_x2=0.2, noise_current=0.05, payload_mass=1.5, payload_time=0.2)


def with_step(setup, step: str):
    return replace(setup, scenario=replace(setup.scenario, jitter_step=step))


@pytest.fixture(scope="module")
def loop(tmp_path_factory):
    require_tools("gcc")
    return prepare_loop(with_step(codegen.default_setup(), "mean"), tmp_path_factory.mktemp("jitter_mean"))


@pytest.mark.parametrize("run,substeps", [(RUNS[0], 1), (RUNS[3], 1), (RUNS[3], 3)],
                         ids=["pid", "extended_observer", "extended_observer_3_substeps"])
def test_mean_step_c_equals_python_bit_for_bit(loop, run, substeps, tmp_path):
    setup = replace(loop.setup, scenario=replace(loop.setup.scenario, plant_substeps=substeps))
    ref = Reference.from_matrix(loop.ref.matrix()[:SHORT_ROWS])
    ref_csv, scenario, log_csv = tmp_path / "ref.csv", tmp_path / "late.scenario", tmp_path / "late.csv"
    write_reference(ref_csv, setup.arm, ref)
    write_scenario(scenario, setup, run, loop.x0, LATE)
    assert "jitter_mean = 1" in scenario.read_text(), "the scenario file does not ask the harness for the mean step"
    run_harness(loop.exe, ref_csv, scenario, log_csv)
    c_log = read_log(log_csv)[1]
    py_log = simulate(setup, ref, run, LoopFunctions.of(setup), faults=LATE, x0=loop.x0)
    every = first_difference(c_log, py_log, log_columns(setup.arm.n), 0.0)
    assert every is None, f"{run.name}: C and Python differ first at step {every[0]} in {every[1]}: {every[2]:.3e}"


def campaign_runs(loop, step: str, jitter: bool = True) -> np.ndarray:
    """max_mm of the robustness spec's first DRAWS draws in its four modes, through libuwh."""
    setup = with_step(loop.setup, step)
    spec = read_spec(ROBUSTNESS, setup, DRAWS)
    lib, ref = library.load(str(loop.exe.parent / library.LIBRARY_NAME)), loop.ref.matrix()
    ctx = engine.Context("", "", setup, tuple(loop.x0))
    out = []
    for row in engine.plan(spec):
        row = row if jitter else {**row, "jitter": 0.0}
        run_setup, faults = scenario_values(setup, row)
        p, plant_p = runtime_values(setup, row)
        result = lib.run(ref, run_setup, mode_run(row["mode"]), engine.initial_state(ctx, plant_p), faults,
                         p, plant_p)
        out.append(result["max_mm"])
    return np.array(out)


def test_mean_step_is_within_the_stated_tolerance_of_the_split_step(loop):
    split, mean = campaign_runs(loop, "split"), campaign_runs(loop, "mean")
    diff = np.abs(mean - split)
    worst = int(diff.argmax())
    assert diff.max() <= JITTER_MEAN_TOL_MM, (f"run {worst}: max error {mean[worst]:.6f} mm with the mean step against "
                                              f"{split[worst]:.6f} mm split: {diff.max():.3e} > {JITTER_MEAN_TOL_MM} mm")
    assert diff.max() > 0, "the mean step gave the split step's numbers: jitter_mean did not reach the loop"


def test_without_jitter_the_two_steps_are_the_same_arithmetic(loop):
    split, mean = campaign_runs(loop, "split", jitter=False), campaign_runs(loop, "mean", jitter=False)
    assert np.array_equal(split, mean), f"without jitter the steps differ: {np.abs(split - mean).max():.3e} mm"


def test_the_step_is_the_specs_else_the_arm_files_else_mean(tmp_path):
    setup = codegen.default_setup()
    base = "seed = 1\nruns = 2\n[param]\njitter = 0.3\n"
    default, split = tmp_path / "default.toml", tmp_path / "split.toml"
    default.write_text(base)
    split.write_text(base + '[scenario]\njitter_step = "split"\n')
    a, b = read_spec(default, setup), read_spec(split, setup)
    assert (a.step_for(setup), b.step_for(setup)) == (JITTER_STEP, "split")
    assert a.step_for(with_step(setup, "split")) == "split", "the arm file's jitter_step was not honoured"
    assert b.step_for(with_step(setup, "mean")) == "split", "the spec's jitter_step did not win over the arm file's"
    assert spec_setup(setup, a.params, a.step_for(setup)).scenario.jitter_step == JITTER_STEP
    bad = tmp_path / "bad.toml"
    bad.write_text(base + '[scenario]\njitter_step = "halves"\n')
    with pytest.raises(ArmFileError, match=r"scenario\.jitter_step.*'split', 'mean'"):
        read_spec(bad, setup)


SHORT_SPEC = """seed = 3
runs = 2
modes = ["extended_observer"]
[scenario]
duration = 0.5
{step}
[param]
jitter = 0.5
noise_x2 = 0.2
"""


def test_a_campaign_records_its_step_and_resumes_only_with_the_same(tmp_path):
    require_tools("gcc")
    from codegen.campaign.engine import read_table, run_campaign
    from codegen.paths import UsageError
    setup = codegen.default_setup()
    tables = {}
    for step in ("split", "mean"):
        spec_file = tmp_path / f"{step}.toml"
        spec_file.write_text(SHORT_SPEC.format(step=f'jitter_step = "{step}"'))
        out = tmp_path / step
        table, manifest = read_table(run_campaign(setup, read_spec(spec_file, setup), out, workers=1))
        assert manifest["jitter_step"] == step, f"campaign.json says {manifest['jitter_step']!r} for a {step} spec"
        tables[step] = table.column("max_mm").to_pylist()
    assert tables["split"] != tables["mean"], "the spec's jitter_step did not reach the runs"
    (tmp_path / "default.toml").write_text(SHORT_SPEC.format(step=""))
    old = read_spec(tmp_path / "default.toml", setup)          # runs "mean" where split's runs are
    with pytest.raises(UsageError, match=r"made with jitter_step = 'split'.*set \[scenario\] jitter_step = 'split'"):
        run_campaign(setup, old, tmp_path / "split", workers=1)
