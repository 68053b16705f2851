"""``python -m codegen faults``: every fault case in C and in Python, against its stated bound."""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from .arm import Arm
from .catalog import all_exports
from .export import render, write
from .faults import FAULT_CASES, FaultCase
from .harness_io import read_log, read_reference, write_reference, write_scenario
from .run import build_harness, error_stats, first_difference, run_harness
from .simulate import RUNS, LoopFunctions, initial_plant_state, log_columns, simulate
from .trajectory import reference

FAULT_RUN = RUNS[3]     # the extended SACD + observers


def run_faults(arm: Arm, results: Path, cases: tuple[FaultCase, ...] = FAULT_CASES) -> dict:
    start = time.monotonic()
    ref = reference(arm)              # first: an unreachable path writes nothing
    results.mkdir(parents=True, exist_ok=True)
    model = results / "generated" / arm.name
    write(render(arm, all_exports(arm)), model)
    exe = build_harness(model.resolve(), arm.name, (results / "build").resolve())
    write_reference(results / "reference.csv", arm, ref)
    ref = read_reference(results / "reference.csv")   # the table both sides read
    x0 = initial_plant_state(arm, ref)
    fns = LoopFunctions.of(arm)
    table = {}
    for case in cases:
        scen = results / f"fault_{case.name}.scenario"
        write_scenario(scen, arm, FAULT_RUN, x0, case.faults)
        run_harness(exe, results / "reference.csv", scen, results / f"fault_{case.name}.csv")
        _, c_log = read_log(results / f"fault_{case.name}.csv")
        py_log = simulate(arm, ref, FAULT_RUN, fns, faults=case.faults)
        n = arm.n
        u = c_log[:, 1 + 3 * n:1 + 4 * n]
        stats = error_stats(c_log, arm.scenario.settle)
        diff = first_difference(c_log, py_log, log_columns(n), 0.0)
        table[case.name] = {**stats, "bound_mm": case.bound_mm, "within_bound": stats["max_mm"] <= case.bound_mm,
                            "voltages_finite": bool(np.all(np.isfinite(u))), "max_abs_u_V": float(np.abs(u).max()),
                            "c_python_bit_identical": diff is None, "what": case.what,
                            "command": f"python -m codegen faults --only {case.name}"}
        print(f"{case.name:11s} max {stats['max_mm']:7.3f} mm (bound {case.bound_mm:4.1f}) median "
              f"{stats['median_mm']:6.3f} mm  max|u| {table[case.name]['max_abs_u_V']:.3f} V  "
              f"C==Python {diff is None}", flush=True)
    summary = {"arm": arm.name, "controller": FAULT_RUN.label, "settle_s": arm.scenario.settle, "cases": table,
               "seconds": round(time.monotonic() - start, 1)}
    (results / "faults.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary
