"""The C harness and the Python reference loop on the same runs: what ``run`` and ``check`` compare."""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ..progress import QUIET, Progress
from .closed_loop import LoopFunctions, Run, log_columns, simulate
from .compare import first_difference
from .harness import Loop
from .harness_io import write_log


def run_both(loop: Loop, runs: tuple[Run, ...], progress: Progress = QUIET) -> tuple[dict, dict]:
    """Every run in C (in the background) and in Python, each log left in the loop's folder
    (RUN.csv from the harness, RUN_python.csv); returns (C logs, Python logs) by run name."""
    setup = loop.setup
    progress(f"running {len(runs)} scenarios in C (background) and in Python")
    with ThreadPoolExecutor(max_workers=1) as pool:
        c_jobs = {r.name: pool.submit(loop.run_c, r, r.name) for r in runs}
        fns = LoopFunctions.of(setup)
        py_logs = {}
        for run in runs:
            py_logs[run.name] = simulate(setup, loop.ref, run, fns)
            write_log(loop.folder / f"{run.name}_python.csv", log_columns(setup.arm.n), py_logs[run.name])
            progress(f"  Python reference: {run.label} done")
        c_logs = {name: job.result() for name, job in c_jobs.items()}
    return c_logs, py_logs


def loop_difference(n: int, c: np.ndarray, py: np.ndarray):
    """(row, column, |difference|) of the first entry where the C and Python logs differ, or None
    (bit for bit)."""
    return first_difference(c, py, log_columns(n), 0.0)
