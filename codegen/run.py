"""The main job: generate, build the C harness, run the paper's scenarios in C and in Python,
compare them step by step, and write results/ (CSVs, figure1.png, summary.json)."""
from __future__ import annotations

import json
import shutil
import subprocess
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from .catalog import all_exports
from .cli import REPO, UsageError, _load
from .export import render, write
from .harness_io import read_log, read_reference, write_log, write_reference, write_scenario
from .simulate import RUNS, LoopFunctions, Run, initial_plant_state, log_columns, simulate
from .trajectory import reference

HARNESS_SRC = REPO / "c_harness"
FIGURE_FLOOR_MM = 1e-3   # errors below 1 um are drawn at the floor (start from rest: 0 at t = 0)


def progress(msg: str, start: float) -> None:
    print(f"[{time.monotonic() - start:5.1f} s] {msg}", flush=True)


def _check(cmd: list[str], what: str) -> None:
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{what} failed ({' '.join(cmd)}):\n{proc.stdout}\n{proc.stderr}")


def build_harness(model_dir: Path, name: str, build_dir: Path) -> Path:
    """Configure and build c_harness/ against a generated model folder; returns the executable."""
    if shutil.which("cmake") is None:
        raise UsageError("cmake is not on PATH: install CMake (>= 3.16) and a C compiler")
    _check(["cmake", "-S", str(HARNESS_SRC), "-B", str(build_dir), "-DCMAKE_BUILD_TYPE=Release",
            f"-DMODEL_DIR={model_dir}", f"-DMODEL_NAME={name}"], "configuring the harness")
    _check(["cmake", "--build", str(build_dir), "--parallel", "2"], "building the harness")
    return build_dir / "uwharness"


def run_harness(exe: Path, ref_csv: Path, scenario: Path, out: Path) -> str:
    """Run the C harness; returns what it printed (its loop and total times)."""
    proc = subprocess.run([str(exe), str(ref_csv), str(scenario), str(out)], capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"harness run {scenario.name} failed (exit {proc.returncode}): {proc.stderr.strip()}")
    return proc.stdout


def first_difference(c_log: np.ndarray, py_log: np.ndarray, columns: list[str], tol: float):
    """(row, column name, |diff|) of the first entry where the logs differ by more than tol."""
    diff = np.abs(c_log - py_log)
    rows, cols = np.nonzero(diff > tol)
    if len(rows) == 0:
        return None
    k = int(np.argmin(rows * diff.shape[1] + cols))
    return int(rows[k]), columns[cols[k]], float(diff[rows[k], cols[k]])


def error_stats(log: np.ndarray, settle: float) -> dict:
    after = log[:, 0] >= settle
    err = log[after, -1]
    return {"max_mm": float(err.max()), "median_mm": float(np.median(err))}


def angle_difference(c_log: np.ndarray, py_log: np.ndarray, n: int) -> float:
    return float(np.abs(c_log[:, 1:1 + n] - py_log[:, 1:1 + n]).max())


def plot_figure1(path: Path, logs: dict[str, np.ndarray], runs: tuple[Run, ...], arm) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for i, run in enumerate(runs):
        log = logs[run.name]
        ax.semilogy(log[:, 0], np.maximum(log[:, -1], FIGURE_FLOOR_MM), lw=1.0, label=f"{i + 1}: {run.label}")
    ax.set_ylim(bottom=FIGURE_FLOOR_MM)
    ax.axvline(arm.scenario.friction_step_time, color="k", ls="--", lw=0.8)
    ax.text(arm.scenario.friction_step_time, ax.get_ylim()[1], " friction +20 %", va="top", fontsize=8)
    ax.set_xlabel("t, s")
    ax.set_ylabel("gripper error, mm")
    ax.set_title(f"{arm.name}: gripper error along the path (C harness)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def print_table(summary: dict) -> None:
    print(f"{'run':22s} {'max mm':>9s} {'median mm':>10s} {'C vs Python |dq| rad':>22s}")
    for name, s in summary["runs"].items():
        print(f"{name:22s} {s['max_mm']:9.3f} {s['median_mm']:10.3f} {s['c_vs_python_max_dq_rad']:22.3e}")


def main_job(arm_file: str | None, results: Path, runs: tuple[Run, ...] = RUNS) -> int:
    start = time.monotonic()
    arm = _load(arm_file)
    progress("inverse kinematics of the reference path", start)
    ref = reference(arm)              # before anything is written: an unreachable path writes nothing
    results = Path(results)
    results.mkdir(parents=True, exist_ok=True)
    model_dir = results / "generated" / arm.name
    progress(f"generating C for {arm.name} into {model_dir}", start)
    write(render(arm, all_exports(arm)), model_dir)
    progress("building the C harness (CMake)", start)
    exe = build_harness(model_dir.resolve(), arm.name, (results / "build").resolve())
    ref_csv = results / "reference.csv"
    write_reference(ref_csv, arm, ref)
    ref = read_reference(ref_csv)     # the Python reference reads the same table as the harness
    x0 = initial_plant_state(arm, ref)
    for run in runs:
        write_scenario(results / f"{run.name}.scenario", arm, run, x0)
    progress(f"running {len(runs)} scenarios in C (background) and in Python", start)
    with ThreadPoolExecutor(max_workers=1) as pool:
        c_jobs = [pool.submit(run_harness, exe, ref_csv, results / f"{r.name}.scenario", results / f"{r.name}.csv")
                  for r in runs]
        fns = LoopFunctions.of(arm)
        py_logs = {}
        for run in runs:
            py_logs[run.name] = simulate(arm, ref, run, fns)
            write_log(results / f"{run.name}_python.csv", log_columns(arm.n), py_logs[run.name])
            progress(f"  Python reference: {run.label} done", start)
        for job in c_jobs:
            job.result()
    progress("comparing C with Python, plotting", start)
    summary = {"arm": arm.name, "settle_s": arm.scenario.settle, "runs": {}}
    c_logs = {}
    for run in runs:
        columns, c_logs[run.name] = read_log(results / f"{run.name}.csv")
        py = py_logs[run.name]
        s = error_stats(c_logs[run.name], arm.scenario.settle)
        s["c_vs_python_max_dq_rad"] = angle_difference(c_logs[run.name], py, arm.n)
        s["bit_identical"] = bool(np.array_equal(c_logs[run.name], py))
        s["label"] = run.label
        summary["runs"][run.name] = s
    plot_figure1(results / "figure1.png", c_logs, runs, arm)
    (results / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print_table(summary)
    progress(f"wrote {results}/summary.json, figure1.png and the CSVs", start)
    return 0
