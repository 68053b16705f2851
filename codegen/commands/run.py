"""``python -m codegen run``: the main job. Generate, build the C harness, run the paper's
scenarios in C and in Python, compare them step by step, and write OUT/ (CSVs, figure1.png,
summary.json)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..description.settings import Setup
from ..extras import figure, no_figure
from ..progress import Progress
from ..simulation.c_vs_python import loop_difference, run_both
from ..simulation.closed_loop import RUNS, WARNING_CAUSES, Run, voltage_limit, warning_counts
from ..simulation.faults import NONE
from ..simulation.compare import angle_difference, error_stats
from ..simulation.harness import prepare_loop

FIGURE_FLOOR_MM = 1e-3   # errors below 1 um are drawn at the floor (start from rest: 0 at t = 0)


def plot_figure1(path: Path, logs: dict[str, np.ndarray], runs: tuple[Run, ...], setup: Setup) -> bool:
    """figure1.png: the gripper error of each run; False (nothing written) without the plots extra."""
    fig = figure(figsize=(8, 4.5))
    if fig is None:
        return False
    ax = fig.subplots()
    for i, run in enumerate(runs):
        log = logs[run.name]
        ax.semilogy(log[:, 0], np.maximum(log[:, -1], FIGURE_FLOOR_MM), lw=1.0, label=f"{i + 1}: {run.label}")
    ax.set_ylim(bottom=FIGURE_FLOOR_MM)
    step = setup.scenario.friction_step_time
    ax.axvline(step, color="k", ls="--", lw=0.8)
    ax.text(step, ax.get_ylim()[1], f" friction x{setup.scenario.friction_step_scale:g}", va="top", fontsize=8)
    ax.set_xlabel("t, s")
    ax.set_ylabel("gripper error, mm")
    ax.set_title(f"{setup.arm.name}: gripper error along the path (C harness)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return True


def print_table(summary: dict) -> None:
    print(f"{'run':22s} {'max mm':>9s} {'median mm':>10s} {'C vs Python |dq| rad':>22s} {'bit-identical':>14s}")
    for name, s in summary["runs"].items():
        print(f"{name:22s} {s['max_mm']:9.3f} {s['median_mm']:10.3f} {s['c_vs_python_max_dq_rad']:22.3e} "
              f"{str(s['bit_identical']):>14s}")


def print_warnings(summary: dict) -> None:
    """One line per run and cause that occurred, with its share of the periods."""
    for name, s in summary["runs"].items():
        for cause, w in s["warnings"].items():
            if w["periods"]:
                print(f"warning: {name}: {100 * w['share']:.1f} % of the periods ({w['periods']}): "
                      f"{WARNING_CAUSES[cause]}")


def main_job(setup: Setup, out: Path, runs: tuple[Run, ...] = RUNS, progress: Progress | None = None,
             trajectory=None) -> dict:
    """Runs every scenario in C (in the background) and in Python; returns the summary."""
    progress = progress or Progress()
    loop = prepare_loop(setup, Path(out), progress, trajectory=trajectory)
    n = setup.arm.n
    c_logs, py_logs = run_both(loop, runs, progress)
    progress("comparing C with Python, plotting")
    summary = {"arm": setup.arm.name, "settle_s": setup.scenario.settle, "runs": {},
               "trajectory": str(trajectory) if trajectory else "the paper's path"}
    for run in runs:
        c, py = c_logs[run.name], py_logs[run.name]
        s = error_stats(c, setup.scenario.settle)
        s["c_vs_python_max_dq_rad"] = angle_difference(c, py, n)
        first = loop_difference(n, c, py)
        s["bit_identical"] = first is None
        if first is not None:
            s["first_difference"] = {"t_s": float(c[first[0], 0]), "column": first[1], "difference": first[2]}
        s["label"] = run.label
        s["warnings"] = warning_counts(setup, c, run, voltage_limit(setup.controller, NONE))
        s["warnings_c_equal_python"] = s["warnings"] == warning_counts(setup, py, run,
                                                                       voltage_limit(setup.controller, NONE))
        summary["runs"][run.name] = s
    if setup.derived_controller:
        summary["derived_controller"] = setup.derived_controller
    plotted = plot_figure1(loop.folder / "figure1.png", c_logs, runs, setup)
    (loop.folder / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print_table(summary)
    print_warnings(summary)
    if not plotted:
        print(no_figure("figure1.png"))
    progress(f"wrote {loop.folder}/summary.json{', figure1.png' if plotted else ''} and the CSVs")
    return summary


def replay(setup: Setup, table, index: int, out: Path) -> int:
    """``run --replay OUT/campaign.parquet --index K``: one campaign run through uwharness; exit 1
    when its numbers differ from the table's."""
    from ..campaign.replay import replay as replay_run
    return 0 if replay_run(setup, table, index, out, Progress())["same"] else 1
