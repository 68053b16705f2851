"""``python -m codegen faults``: every fault case in C and in Python, against its bound (the stated
one on the built-in arm; scaled by the arm's nominal elsewhere, ``simulation.faults.case_bounds``)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..columns import log_layout
from ..description.settings import Setup
from ..progress import Progress
from ..simulation.closed_loop import RUNS, LoopFunctions, log_columns, simulate, voltage_limit, warning_counts
from ..simulation.compare import error_stats, first_difference
from ..paths import DEFAULT_ARM
from ..simulation.faults import FAULT_CASES, NOMINAL_MM, NONE, FaultCase, case_bounds
from ..simulation.harness import prepare_loop

FAULT_RUN = RUNS[3]     # the extended SACD + observers


def stated_nominal(setup: Setup, trajectory, nominal_mm: float | None) -> tuple[float | None, str]:
    """(the nominal max error the bounds are judged at, where it comes from): ``nominal_mm`` when the
    caller states one, else NOMINAL_MM on the built-in arm on the paper's path with its own settings
    (where the stated bounds were set), else none (the bounds follow the measured nominal)."""
    if nominal_mm is not None:
        return nominal_mm, "--nominal-mm"
    builtin = (Path(setup.arm.source).resolve() == DEFAULT_ARM.resolve() and trajectory is None
               and not setup.derived_controller)
    return (NOMINAL_MM, "the built-in arm") if builtin else (None, "none: the bounds scale with the measured one")


def run_faults(setup: Setup, out: Path, cases: tuple[FaultCase, ...] = FAULT_CASES,
               progress: Progress | None = None, trajectory=None, nominal_mm: float | None = None) -> dict:
    """Every case in C and in Python; the summary's ``failed`` names the cases out of their bound,
    with a non-finite voltage, or where C and Python differ."""
    progress = progress or Progress()
    loop = prepare_loop(setup, Path(out), progress, trajectory=trajectory)
    fns = LoopFunctions.of(setup)
    n, table = setup.arm.n, {}
    nominal = error_stats(loop.run_c(FAULT_RUN, "fault_none", NONE), setup.scenario.settle)["max_mm"]
    stated, source = stated_nominal(setup, trajectory, nominal_mm)
    bounds = case_bounds(cases, nominal, stated)
    for case in cases:
        progress(f"fault case {case.name}: {case.what}")
        c_log = loop.run_c(FAULT_RUN, f"fault_{case.name}", case.faults)
        py_log = simulate(setup, loop.ref, FAULT_RUN, fns, faults=case.faults)
        u = c_log[:, log_layout(n)["u"]]
        stats = error_stats(c_log, setup.scenario.settle)
        diff = first_difference(c_log, py_log, log_columns(n), 0.0)
        bound = bounds[case.name]
        within = None if bound is None else stats["max_mm"] <= bound
        table[case.name] = {**stats, "bound_mm": bound, "within_bound": within,
                            "voltages_finite": bool(np.all(np.isfinite(u))), "max_abs_u_V": float(np.abs(u).max()),
                            "c_python_bit_identical": diff is None, "what": case.what,
                            "warnings": warning_counts(setup, c_log, FAULT_RUN, voltage_limit(setup.controller,
                                                                                              case.faults)),
                            "command": f"python -m codegen faults --only {case.name}"}
        judged = f"bound {bound:4.1f}" if bound is not None else "the bounds' reference"
        print(f"{'':9s}max {stats['max_mm']:7.3f} mm ({judged}) median "
              f"{stats['median_mm']:6.3f} mm  max|u| {table[case.name]['max_abs_u_V']:.3f} V  "
              f"C==Python {diff is None}", flush=True)
    failed = [name for name, r in table.items()
              if r["within_bound"] is False or not r["voltages_finite"] or not r["c_python_bit_identical"]]
    summary = {"arm": setup.arm.name, "controller": FAULT_RUN.label, "settle_s": setup.scenario.settle,
               "nominal": {"measured_mm": nominal, "stated_mm": stated, "stated_by": source},
               "cases": table, "failed": failed, "seconds": round(progress.elapsed(), 1)}
    if setup.derived_controller:
        summary["derived_controller"] = setup.derived_controller
    (loop.folder / "faults.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary
