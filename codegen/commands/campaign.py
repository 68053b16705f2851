"""``python -m codegen campaign``: a robustness campaign on Dask -> OUT/campaign.parquet, the
summary (summary.json, summary.md) and the plots (cdf.png, sensitivity.png, map.png)."""
from __future__ import annotations

import os
from pathlib import Path

from ..campaign.engine import run_campaign
from ..campaign.spec import read_spec
from ..campaign.summary import print_summary, summarize
from ..description.settings import Setup
from ..paths import UsageError
from ..progress import Progress


def campaign(setup: Setup, spec_path, out: Path, runs: int | None = None, workers: int | None = None,
             scheduler: str | None = None, arm_args: list[str] | None = None, progress: Progress | None = None) -> dict:
    """Reads the spec (every error before anything is written), runs or resumes, summarises."""
    progress = progress or Progress()
    spec = read_spec(spec_path, setup, runs)
    _check_out(Path(out))
    table = run_campaign(setup, spec, Path(out), workers, scheduler, progress, arm_args)
    summary = summarize(table)
    print_summary(summary)
    progress(f"wrote {Path(out)}/summary.json, summary.md, cdf.png, sensitivity.png, map.png")
    return summary


def _check_out(out: Path) -> None:
    """--out must be creatable before a cluster starts: its nearest existing folder writable."""
    existing = next(p for p in (out.absolute(), *out.absolute().parents) if p.exists())
    if not (existing.is_dir() and os.access(existing, os.W_OK | os.X_OK)):
        raise UsageError(f"--out {out}: {existing} is not a writable folder: give another --out")
