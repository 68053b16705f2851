"""The tuner: controller settings of one mode that minimise a robust objective over a campaign.

Every trial is a campaign of the spec's draws (faults, payload, friction step, plant fluid
coefficients...) run on the Dask engine: the harness is built ONCE with the controller's settings
as runtime parameters (``parameters.with_controller_runtime``), and each trial submits its rows to
``engine.run_batch`` with ``controller.<field>`` keys. Objective: a quantile (default p95) of the
runs' max gripper error; a run that diverges counts as PENALTY_MM.

Optimiser: Optuna's TPE (multivariate), seeded: it handles a bounded, log-scaled space of six
gains with a few hundred evaluations, needs no population size (CMA-ES would spend most of a
200-trial budget adapting its covariance) and is sequential, so a trial's suggestion depends only
on the earlier trials' objectives, which do not depend on the worker count: the study is
deterministic for a seed. Trial 0 is the setup's own settings (the baseline). Storage: SQLite in
OUT (tuning.db), so an interrupted study resumes; a resumed TPE restarts its random stream, so a
resumed study is reproducible from its database, not bit-equal to an uninterrupted one.
Pruning (Optuna's MedianPruner, default on): a trial runs its draws PRUNE_STEP at a time, reports
the objective of the draws so far after each step, and stops when that is worse than the median of
the earlier trials at the same step (the same draws, so the values compare); a pruned trial is told
as PRUNED and never becomes the best. The steps do not depend on the worker count (each step's
draws are split over the workers), so a pruned study is deterministic for a seed as well; it is not
the unpruned study (the sampler sees other trials): tests/test_tune.py holds its result within
PRUNED_TOLERANCE of the unpruned one on a small study.
Validation: the baseline and the best settings on held-out draws (the spec's seed + HOLDOUT_SEED).
"""
from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..description import parameters as rt
from ..description.settings import Setup
from ..extras import figure, no_figure
from ..paths import UsageError
from ..progress import QUIET, Progress
from ..simulation.harness import prepare_loop
from . import engine, library
from .spec import Spec, mode_run, spec_setup

PENALTY_MM = 1e4          # mm, the max error a diverged run counts with
HOLDOUT_SEED = 1000       # held-out draws: the spec's seed + this
STUDY = "tune"
PRUNE_STEP = 10           # draws per pruning step (a trial reports its objective after each)
PRUNED_TOLERANCE = 0.10   # the held-out objective of a pruned study within this share of the unpruned one's
                          # (tests/test_tune.py, a small study of the built-in arm)
# field -> (low factor, high factor) around the setup's value, log-uniform
SPACE = {"g_star": (0.05, 10.0), "k_obs": (0.1, 30.0), "tau_filter": (0.2, 5.0), "k_p": (0.25, 4.0),
         "k_i": (0.1, 10.0), "k_d": (0.25, 4.0)}
DEFAULT_SPEC = """# uwcodegen tune's default campaign: the uncertainties the paper's law has to hold up under
seed = 18
runs = 50
modes = ["extended_observer"]
batch = 10
failure_mm = 50.0

[param]
"plant.fluid_scale" = { dist = "uniform", low = 0.8, high = 1.6 }          # plant drag, added mass x this
friction_step_scale = { dist = "uniform", low = 0.8, high = 1.6 }        # k_v, M_fr x this at friction_step_time
friction_step_time = { dist = "uniform", low = 0.3, high = 1.0 }         # s
payload_mass = { dist = "uniform", low = 0.0, high = 1.0 }               # kg, grasped at payload_time
payload_time = 0.5                                                       # s
noise_x2 = { dist = "log-uniform", low = 0.01, high = 0.5 }              # rad/s, motor-speed noise
noise_current = { dist = "uniform", low = 0.0, high = 0.1 }              # A
encoder_counts = { dist = "choice", values = [16384, 65536, 0] }         # counts/rev (0: ideal)
jitter = { dist = "uniform", low = 0.0, high = 0.5 }                     # control periods of delay
"""


@dataclass
class Tuner:
    """A built harness and a Dask connection: evaluates controller settings on a spec's draws."""
    ctx: engine.Context
    connection: engine.Connection
    base: dict                  # field -> the setup's value
    quantile: float
    workers: int = 1

    def rows(self, spec: Spec, settings: dict) -> list[dict]:
        return trial_rows(engine.plan(spec), settings)

    def _run(self, rows: list[dict], batch: int) -> list[dict]:
        """The rows on the cluster in tasks of at most ``batch``, spread over the workers; results in
        row order (deterministic whatever ran them)."""
        size = max(1, min(batch, -(-len(rows) // self.workers)))
        client = self.connection.client
        futures = [client.submit(engine.run_batch, self.ctx, rows[k:k + size], pure=False)
                   for k in range(0, len(rows), size)]
        return [r for f in futures for r in f.result()]

    def evaluate(self, spec: Spec, settings: dict, batch: int, trial=None) -> dict | None:
        """The objective and the runs' numbers of one set of settings over the spec's draws. With a
        ``trial``: PRUNE_STEP draws at a time, each step's objective reported to it; None when its
        pruner stops it."""
        rows = self.rows(spec, settings)
        step = PRUNE_STEP if trial is not None else len(rows)
        results = []
        for k, first in enumerate(range(0, len(rows), step)):
            results += self._run(rows[first:first + step], batch)
            if trial is not None and first + step < len(rows):
                trial.report(self.summary(results)["objective"], k)
                if trial.should_prune():
                    trial.set_user_attr("draws_run", len(results))
                    return None
        return self.summary(results)

    def summary(self, results: list[dict]) -> dict:
        """The objective (the quantile of the runs' max error, a diverged run PENALTY_MM) and more."""
        max_mm = np.array([r["max_mm"] if r["finite"] and math.isfinite(r["max_mm"]) else PENALTY_MM
                           for r in results])
        return {"objective": float(np.quantile(max_mm, self.quantile)), "median_of_max_mm": float(np.median(max_mm)),
                "worst_mm": float(max_mm.max()), "diverged": int(sum(not r["finite"] for r in results))}


def trial_rows(rows: list[dict], settings: dict) -> list[dict]:
    """The campaign's rows with the trial's controller settings (engine.run_batch's controller.* keys)."""
    keys = {f"controller.{k}": float(v) for k, v in settings.items()}
    return [{**row, **keys} for row in rows]


def tuning_spec(spec: Spec, mode: str, trajectory) -> Spec:
    """The spec as a tuner runs it: one mode, the command's trajectory."""
    if any(n.startswith("controller.") for n in spec.params):
        raise UsageError(f"{spec.path}: [param] sweeps controller settings "
                         f"({', '.join(n for n in spec.params if n.startswith('controller.'))}): the tuner chooses "
                         "them; remove them from the spec")
    return replace(spec, modes=(mode_run(mode),), trajectory=Path(trajectory).resolve() if trajectory else
                   spec.trajectory)


def suggest(trial, base: dict, control_period: float) -> dict:
    out = {}
    for field, (lo, hi) in SPACE.items():
        low, high = base[field] * lo, base[field] * hi
        if field == "tau_filter":
            low = max(low, control_period)
        out[field] = trial.suggest_float(field, low, high, log=True)
    return out


def _config_digest(setup: Setup, spec: Spec, mode: str, quantile: float, seed: int, prune: bool = True) -> str:
    what = [setup.arm.sha256, spec.digest(), mode, quantile, seed, {k: list(v) for k, v in SPACE.items()}]
    if spec.step_for(setup) != "split":         # studies from before the option ran "split"
        what.append(spec.step_for(setup))
    if not prune:
        what.append("no pruning")
    return hashlib.sha256(json.dumps(what, default=str).encode()).hexdigest()


def build(setup: Setup, spec: Spec, out: Path, connection, quantile: float, progress: Progress) -> Tuner:
    """Generate and build the harness once (controller settings runtime)."""
    base = {f: getattr(setup.controller, f) for f in SPACE}
    setup = rt.with_controller_runtime(spec_setup(setup, spec.params, spec.step_for(setup)), tuple(SPACE))
    loop = prepare_loop(setup, out / "build", progress, trajectory=spec.trajectory)
    ref = engine.cut_reference(loop.ref.matrix(), spec.duration)
    np.save(out / "build" / engine.REFERENCE, ref)
    ctx = engine.Context(str((loop.exe.parent / library.LIBRARY_NAME).resolve()),
                         str((out / "build" / engine.REFERENCE).resolve()), setup, tuple(float(v) for v in loop.x0))
    workers = len(connection.client.scheduler_info(n_workers=-1)["workers"]) or 1
    return Tuner(ctx, connection, base, quantile, workers)


def tune(setup: Setup, spec: Spec, out: Path, trials: int, mode: str = "extended_observer", quantile: float = 0.95,
         seed: int = 0, workers=None, scheduler=None, holdout_runs: int | None = None,
         progress: Progress = QUIET, prune: bool = True) -> dict:
    """Runs (or resumes) the study into ``out``; writes tuned.toml, trials.parquet, tuning.json and
    objective.png; returns the tuning summary. ``prune``: Optuna's MedianPruner on PRUNE_STEP draws."""
    out = Path(out)
    connection = engine.client_for(workers, scheduler)     # a bad --scheduler: before anything is written
    try:
        return _tune(setup, spec, out, trials, mode, quantile, seed, connection, holdout_runs, progress, prune)
    finally:
        connection.close()


def _tune(setup, spec, out, trials, mode, quantile, seed, connection, holdout_runs, progress, prune) -> dict:
    import optuna
    out.mkdir(parents=True, exist_ok=True)
    digest = _config_digest(setup, spec, mode, quantile, seed, prune)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(study_name=STUDY, storage=f"sqlite:///{(out / 'tuning.db').resolve()}",
                                sampler=optuna.samplers.TPESampler(seed=seed, multivariate=True),
                                pruner=optuna.pruners.MedianPruner() if prune else optuna.pruners.NopPruner(),
                                direction="minimize", load_if_exists=True)
    if study.user_attrs.get("digest", digest) != digest:
        raise UsageError(f"--out {out}: holds a tuning study of another arm, spec, mode, quantile, seed or "
                         f"jitter_step (studies made before that option ran 'split'; tune's default is "
                         f"{spec.step_for(setup)!r} here): give another --out, or delete {out / 'tuning.db'} to start over")
    study.set_user_attr("digest", digest)
    tuner = build(setup, spec, out, connection, quantile, progress)
    finished = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)
    done = [t for t in study.trials if t.state in finished]
    if not study.trials:
        study.enqueue_trial(dict(tuner.base))                # trial 0: the setup's own settings
    start = time.monotonic()
    _optimise(study, tuner, spec, max(0, trials - len(done)), setup.controller.control_period, progress)
    train_s = time.monotonic() - start
    best = dict(study.best_params)
    holdout = replace(spec, seed=spec.seed + HOLDOUT_SEED, runs=holdout_runs or spec.runs)
    check = {name: {"training": tuner.evaluate(spec, s, spec.batch)["objective"],
                    "held_out": tuner.evaluate(holdout, s, spec.batch)} for name, s in
             (("baseline", tuner.base), ("tuned", best))}
    n_workers = len(connection.client.scheduler_info(n_workers=-1)["workers"])
    summary = {"arm": setup.arm.name, "mode": mode, "objective": f"p{quantile * 100:g} of max gripper error, mm",
               "spec": str(spec.path), "draws": spec.runs, "held_out_draws": holdout.runs,
               "held_out_seed": holdout.seed, "trials": len(study.trials), "seed": seed, "workers": n_workers,
               "seconds_this_session": round(train_s, 1), "baseline": tuner.base, "tuned": best,
               "pruned": sum(t.state == optuna.trial.TrialState.PRUNED for t in study.trials),
               "pruner": f"optuna MedianPruner, every {PRUNE_STEP} draws" if prune else "none",
               "baseline_objective_mm": {"training": check["baseline"]["training"],
                                         "held_out": check["baseline"]["held_out"]["objective"]},
               "tuned_objective_mm": {"training": check["tuned"]["training"],
                                      "held_out": check["tuned"]["held_out"]["objective"]},
               "sampler": "optuna TPESampler(multivariate=True, seed)"}
    write_outputs(out, study, summary)
    return summary


def _optimise(study, tuner: Tuner, spec: Spec, n: int, control_period: float, progress: Progress) -> None:
    import optuna
    if n == 0:
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress as Bar, TextColumn, TimeRemainingColumn
    bar = Bar(TextColumn("trials"), BarColumn(), MofNCompleteColumn(), TextColumn("best {task.fields[best]}"),
              TimeRemainingColumn(), disable=not progress.enabled)
    with bar:
        task = bar.add_task("trials", total=n, best="-")
        for _ in range(n):
            trial = study.ask()
            settings = suggest(trial, tuner.base, control_period)
            result = tuner.evaluate(spec, settings, spec.batch, trial)
            if result is None:
                study.tell(trial, state=optuna.trial.TrialState.PRUNED)
            else:
                for k, v in result.items():
                    trial.set_user_attr(k, v)
                study.tell(trial, result["objective"])
            bar.update(task, advance=1, best=f"{study.best_value:.3f} mm")


def write_outputs(out: Path, study, summary: dict) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq
    rows = [{"trial": t.number, "state": t.state.name, "objective_mm": t.value, **t.params, **t.user_attrs}
            for t in study.trials]
    columns = dict.fromkeys(k for r in rows for k in r)      # a pruned trial has no full-run numbers
    rows = [{k: r.get(k) for k in columns} for r in rows]
    pq.write_table(pa.Table.from_pylist(rows), out / "trials.parquet")
    (out / "tuning.json").write_text(json.dumps(summary, indent=2) + "\n")
    (out / "tuned.toml").write_text(tuned_toml(summary))
    if not plot_objective(out / "objective.png", rows, summary):
        print(no_figure("objective.png"))


def tuned_toml(summary: dict) -> str:
    o = summary["tuned_objective_mm"]
    lines = [f"# Tuned by uwcodegen tune for {summary['arm']} ({summary['mode']}, {summary['trials']} trials x "
             f"{summary['draws']} draws): {summary['objective']} {o['training']:.4g} on the training draws, "
             f"{o['held_out']:.4g} on {summary['held_out_draws']} held-out draws (baseline "
             f"{summary['baseline_objective_mm']['training']:.4g} / {summary['baseline_objective_mm']['held_out']:.4g}).",
             "[controller]"]
    lines += [f"{k} = {float(v)!r}" for k, v in summary["tuned"].items()]   # exact: pasted, the same run
    return "\n".join(lines) + "\n"


def plot_objective(path: Path, rows: list[dict], summary: dict) -> bool:
    """objective.png; False (nothing written) without the plots extra."""
    fig = figure(figsize=(7, 4))
    if fig is None:
        return False
    done = [(r["trial"], r["objective_mm"]) for r in rows if r["state"] == "COMPLETE"]   # not the pruned
    x = np.array([d[0] for d in done])
    y = np.array([d[1] for d in done])
    ax = fig.subplots()
    ax.semilogy(x, y, ".", ms=4, label="trial")
    ax.semilogy(x, np.minimum.accumulate(y), "-", lw=1.2, label="best so far")
    ax.axhline(summary["tuned_objective_mm"]["held_out"], color="k", ls="--", lw=0.8, label="tuned, held-out draws")
    ax.set_xlabel("trial")
    ax.set_ylabel(summary["objective"])
    ax.set_title(f"{summary['arm']}: tuning {summary['mode']}")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return True
