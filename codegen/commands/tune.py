"""``python -m codegen tune``: controller settings of one mode tuned on a campaign of draws
(codegen/campaign/tune.py) -> OUT/tuned.toml, trials.parquet, tuning.json, objective.png."""
from __future__ import annotations

import json
import tempfile
from dataclasses import replace
from pathlib import Path

from ..campaign.spec import read_spec
from ..campaign.tune import DEFAULT_SPEC, tune, tuning_spec
from ..description.settings import Setup
from ..progress import Progress


def load_spec(setup: Setup, spec_path, runs: int | None, trajectory):
    """The given spec, or the built-in one (DEFAULT_SPEC) along ``trajectory`` (the tuner runs the
    command's trajectory either way)."""
    if spec_path:
        return read_spec(spec_path, setup, runs)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "tune_spec.toml"
        path.write_text(DEFAULT_SPEC + f"\n[scenario]\ntrajectory = {json.dumps(str(Path(trajectory).resolve()))}\n")
        return replace(read_spec(path, setup, runs), path=Path("(built-in tune spec)"))


def run_tune(setup: Setup, args, out: Path) -> dict:
    spec = tuning_spec(load_spec(setup, args.spec, args.runs, args.trajectory), args.mode, args.trajectory)
    progress = Progress()
    summary = tune(setup, spec, out, args.trials, args.mode, args.quantile, args.seed, args.workers, args.scheduler,
                   args.held_out_runs, progress, prune=not args.no_prune)
    for name in ("baseline", "tuned"):
        o = summary[f"{name}_objective_mm"]
        print(f"{name:9s} {summary['objective']}: training {o['training']:.3f}, held-out {o['held_out']:.3f}  "
              + ", ".join(f"{k} = {v:.4g}" for k, v in summary[name].items()))
    print(f"wrote {out}/tuned.toml, trials.parquet, tuning.json, objective.png ({summary['trials']} trials, "
          f"{summary['pruned']} pruned, {summary['seconds_this_session']} s)")
    return summary
