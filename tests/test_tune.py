"""python -m codegen tune: bad options refused by field, and a small study that writes its outputs,
starts from the setup's own settings and resumes."""
import json
import tomllib

import pyarrow.parquet as pq
import pytest

from codegen.campaign.tune import trial_rows
from codegen.commands.cli import main
from codegen.paths import DEFAULT_ARM

TRAJECTORY = str(DEFAULT_ARM.parents[3] / "examples" / "trajectories" / "puma3_line.toml")


def test_trial_rows_carry_the_controller_settings_as_runtime_keys():
    rows = trial_rows([{"run": 0, "mode": "extended_observer"}], {"k_p": 12.0, "g_star": 5000.0})
    assert rows == [{"run": 0, "mode": "extended_observer", "controller.k_p": 12.0, "controller.g_star": 5000.0}]


@pytest.mark.parametrize("args,fragment", [(["--trials", "0"], "--trials"), (["--quantile", "1.5"], "--quantile"),
                                           (["--sampler", "cma"], "unrecognized arguments: --sampler"),
                                           (["--mode", "fast"], "--mode")])
def test_bad_tuning_options_are_refused_by_name_and_write_nothing(args, fragment, tmp_path, capsys):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exc:
        main(["tune", "--trajectory", TRAJECTORY, "--out", str(out), *args])
    assert exc.value.code == 2 and fragment in capsys.readouterr().err
    assert not out.exists()


def test_a_bad_scheduler_is_refused_before_anything_is_written(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["tune", "--trajectory", TRAJECTORY, "--scheduler", "nowhere", "--out", str(out)]) == 2
    assert "--scheduler 'nowhere'" in capsys.readouterr().err and not out.exists()


def test_a_spec_that_sweeps_controller_settings_is_refused(tmp_path, capsys):
    spec = tmp_path / "spec.toml"
    spec.write_text('seed = 1\nruns = 2\n[param]\n"controller.k_p" = { dist = "uniform", low = 5.0, high = 20.0 }\n')
    out = tmp_path / "out"
    assert main(["tune", "--trajectory", TRAJECTORY, "--spec", str(spec), "--out", str(out)]) == 2
    assert "the tuner chooses them" in capsys.readouterr().err and not out.exists()


def test_a_small_study_writes_its_outputs_starts_from_the_baseline_and_resumes(tmp_path):
    out = tmp_path / "tune"
    base = ["tune", "--trajectory", TRAJECTORY, "--runs", "2", "--held-out-runs", "2", "--workers", "1",
            "--out", str(out)]
    assert main(base + ["--trials", "2"]) == 0
    summary = json.loads((out / "tuning.json").read_text())
    trials = pq.read_table(out / "trials.parquet").to_pylist()
    assert [t["trial"] for t in trials] == [0, 1]
    assert trials[0]["g_star"] == 7000.0 and trials[0]["k_p"] == 10.0, "trial 0 is the arm file's settings"
    tuned = tomllib.loads((out / "tuned.toml").read_text())["controller"]
    assert tuned == summary["tuned"] and set(tuned) == {"g_star", "k_obs", "tau_filter", "k_p",
                                                                        "k_i", "k_d"}
    best = min(t["objective_mm"] for t in trials)
    assert summary["tuned_objective_mm"]["training"] == pytest.approx(best), "tuned = the best trial, re-evaluated"
    # (tuned <= baseline would hold by construction: trial 0 is the baseline and the tuned is the best trial)
    assert summary["baseline_objective_mm"]["training"] == pytest.approx(trials[0]["objective_mm"]), \
        "the baseline is trial 0, the arm file's settings, re-evaluated"
    assert (out / "objective.png").stat().st_size > 0
    assert main(base + ["--trials", "3"]) == 0
    again = pq.read_table(out / "trials.parquet").to_pylist()
    assert [t["trial"] for t in again] == [0, 1, 2] and again[:2] == trials, "resumed: the first trials kept"


def test_a_pruned_study_reaches_the_unpruned_objective_within_its_tolerance(tmp_path):
    """Optuna's MedianPruner stops trials after PRUNE_STEP draws: the tuned held-out objective stays
    within PRUNED_TOLERANCE of the same study without pruning, and some trials were pruned."""
    from codegen.campaign.tune import PRUNE_STEP, PRUNED_TOLERANCE
    base = ["tune", "--trajectory", TRAJECTORY, "--trials", "16", "--runs", str(3 * PRUNE_STEP), "--workers", "1"]
    summaries = {}
    for label, extra in (("pruned", []), ("unpruned", ["--no-prune"])):
        assert main(base + extra + ["--out", str(tmp_path / label)]) == 0
        summaries[label] = json.loads((tmp_path / label / "tuning.json").read_text())
    assert summaries["pruned"]["pruned"] > 0 and summaries["unpruned"]["pruned"] == 0
    pruned, unpruned = (summaries[k]["tuned_objective_mm"]["held_out"] for k in ("pruned", "unpruned"))
    assert pruned <= unpruned * (1 + PRUNED_TOLERANCE), (f"held-out p95 {pruned:.3f} mm pruned vs {unpruned:.3f} mm "
                                                          f"unpruned: more than {PRUNED_TOLERANCE:.0%} worse")
