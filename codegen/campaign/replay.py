"""Replaying one run of a campaign table with the ``uwharness`` executable (the scenario and
reference files of ``run``), so a table row can be checked against an independent path and
its log looked at."""
from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pyarrow.compute as pc

from ..columns import log_layout
from ..description.settings import Setup
from ..paths import UsageError
from ..progress import QUIET, Progress
from ..simulation.closed_loop import voltage_limit
from ..simulation.compare import error_stats
from ..simulation.harness import prepare_loop
from ..simulation.harness_io import read_log, write_reference, write_scenario
from ..simulation.trajectory import Reference
from ..tools import run as run_tool
from .engine import Context, cut_reference, initial_state, read_table
from .spec import mode_run, runtime_values, scenario_values, spec_setup

COMPARED = ("max_mm", "median_mm", "max_abs_u_V", "saturated_s", "finite")
DIVERGED_TOL = 1e-6      # s, the executable prints the time of divergence with 6 decimals


def log_summary(log: np.ndarray, n: int, settle: float, limit: float, ts: float) -> dict:
    """The library's summary numbers from a harness log (one row per period)."""
    stats = error_stats(log, settle)
    u = np.abs(log[:, log_layout(n)["u"]])
    saturated = int(np.any(u >= limit, axis=1).sum()) if limit > 0 else 0
    return {"max_mm": stats["max_mm"], "median_mm": stats["median_mm"], "max_abs_u_V": float(u.max()),
            "saturated_s": saturated * ts, "finite": True}


def replay(setup: Setup, table_path, index: int, out: Path, progress: Progress = QUIET) -> dict:
    """Runs table row ``index`` through uwharness into ``out``; returns both sets of numbers."""
    table, manifest = read_table(table_path)
    if setup.arm.sha256 != manifest["arm_sha256"]:
        raise UsageError(f"{table_path}: the campaign ran on another arm file "
                         f"(sha256 {manifest['arm_sha256'][:12]}...): "
                         f"give the arm arguments of its replay command ({' '.join(manifest['arm_args']) or 'none'})")
    rows = table.filter(pc.equal(table.column("run"), index)).to_pylist()
    if not rows:
        raise UsageError(f"--index {index}: no such run in {table_path} (runs 0..{table.num_rows - 1})")
    row = rows[0]
    out = Path(out)
    # the names of the swept parameters; campaigns from before jitter_step ran "split"
    setup = spec_setup(setup, manifest["distributions"], manifest.get("jitter_step", "split"))
    loop = prepare_loop(setup, out, progress, trajectory=manifest["trajectory"] or None)
    n, ts = setup.arm.n, setup.controller.control_period
    m = cut_reference(loop.ref.matrix(), manifest["duration"])
    ref_csv = out / f"replay_{index}_reference.csv"
    write_reference(ref_csv, setup.arm, Reference.from_matrix(m))
    run_setup, faults = scenario_values(setup, row)
    p, plant_p = runtime_values(setup, row)
    x0 = initial_state(Context("", "", setup, tuple(loop.x0)), plant_p)
    scenario, log_csv = out / f"replay_{index}.scenario", out / f"replay_{index}.csv"
    write_scenario(scenario, run_setup, mode_run(row["mode"]), x0, faults, p, plant_p)
    progress(f"replaying run {index} ({row['mode']}) with {loop.exe.name}")
    proc = run_tool([loop.exe, ref_csv, scenario, log_csv])
    if proc.returncode == 0:
        got = log_summary(read_log(log_csv)[1], n, setup.scenario.settle, voltage_limit(setup.controller, faults), ts)
        same = all(got[k] == row[k] for k in COMPARED)
    elif proc.returncode == 1 and (hit := re.search(r"t = ([0-9.]+) s", proc.stderr)):
        got = {"finite": False, "diverged_at_s": float(hit.group(1))}
        same = not row["finite"] and math.isclose(got["diverged_at_s"], row["diverged_at_s"], abs_tol=DIVERGED_TOL)
    else:
        raise RuntimeError(f"uwharness failed on {scenario} (exit {proc.returncode}): {proc.stderr.strip()}")
    result = {"run": index, "mode": row["mode"], "table": {k: row[k] for k in COMPARED + ("diverged_at_s",)},
              "replay": got, "same": same, "scenario": str(scenario), "log": str(log_csv) if got["finite"] else None}
    (out / f"replay_{index}.json").write_text(json.dumps(result, indent=2) + "\n")
    for k in COMPARED:
        print(f"{k:14s} table {row[k]!r:>24}  replay {got.get(k)!r:>24}")
    print(f"replay of run {index}: {'the same numbers' if same else 'DIFFERENT numbers'}; "
          f"wrote {out}/replay_{index}.json")
    return result
