"""``python -m codegen publish``: regenerate the figures the docs quote into docs/figures/.

Runs the main job, the fault cases, the embedded report and the benchmarks into a scratch folder
and copies only their small, quotable outputs (JSON summaries and PNG figures); when the folder is
a checkout's docs/figures, re-renders the tables of its README and docs/*.md from them
(codegen/doc_tables.py). Only this command writes into tracked files; every other command writes
where --out says.
"""
from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

from ..description.settings import Setup
from ..doc_tables import render
from ..embedded.plc import find_matiec
from ..paths import ToolMissing
from ..progress import Progress
from .bench import run_bench
from .faults import run_faults
from .report import embedded_report
from .run import main_job

PUBLISHED = ("summary.json", "figure1.png", "faults.json", "embedded.json", "bench.json", "scaling.png")


def publish(setup: Setup, out: Path, progress: Progress | None = None) -> list[Path]:
    progress = progress or Progress()
    try:        # the PLC figures are tracked: without matiec they would be dropped, not kept
        find_matiec()
    except ToolMissing as exc:
        raise ToolMissing(f"publish writes the PLC figures too: {exc}") from None
    with tempfile.TemporaryDirectory() as t:
        work = Path(t)
        progress("main job")
        main_job(setup, work / "run", progress=progress)
        progress("fault cases")
        run_faults(setup, work / "faults", progress=progress)
        progress("embedded report")
        embedded_report(setup, work / "report" / "embedded.json", progress=progress)
        progress("benchmarks")
        run_bench(setup, work / "bench", progress=progress)
        out.mkdir(parents=True, exist_ok=True)
        written = []
        for name in PUBLISHED:
            source = next(work.glob(f"*/{name}"))
            shutil.copyfile(source, out / name)
            written.append(out / name)
    root = docs_root(out)
    if root is not None:
        written += render(root, out)
    return written


def docs_root(figures: Path) -> Path | None:
    """The checkout whose docs quote ``figures`` (``ROOT/docs/figures`` beside ``ROOT/README.md``),
    or None: publishing elsewhere re-renders nothing."""
    figures = figures.resolve()
    root = figures.parent.parent
    return root if figures.parent.name == "docs" and (root / "README.md").is_file() else None
