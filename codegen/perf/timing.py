"""Timing of the generated C, of CasADi from Python, of the closed loop and of generation.

Every time is a median over repeated timed loops; ratios are formed by the caller from figures
measured in the same run. C is built with ``C_FLAGS`` (gcc).
"""
from __future__ import annotations

import json
import re
import time
from pathlib import Path

import numpy as np

from ..description.settings import Setup
from ..export.catalog import all_exports
from ..export.render import render, write
from ..model.drives import controller_step
from ..model.dynamics import forward_dynamics, inverse_dynamics, mass_matrix
from ..paths import BENCH_SOURCES
from ..simulation.closed_loop import RUNS, Buffered, LoopFunctions, simulate
from ..simulation.harness import prepare_loop, run_harness
from ..simulation.harness_io import write_scenario
from ..tools import run_checked

C_FLAGS = "-O2 -std=c99 -fno-math-errno"     # bench/CMakeLists.txt and the Pinocchio build use the same
TIMED = ("rnea", "mass_matrix", "forward_dynamics", "controller_step")


def median_ns(fn, repeats: int, min_seconds: float = 0.01) -> float:
    calls = 1
    while True:
        t0 = time.perf_counter_ns()
        for _ in range(calls):
            fn()
        if time.perf_counter_ns() - t0 > min_seconds * 1e9 or calls > 1 << 20:
            break
        calls *= 2
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        for _ in range(calls):
            fn()
        samples.append((time.perf_counter_ns() - t0) / calls)
    return float(np.median(samples))


def _build(cmake_dir: Path, build: Path, defs: dict) -> None:
    run_checked(["cmake", "-S", cmake_dir, "-B", build, "-DCMAKE_BUILD_TYPE=Release",
                 *[f"-D{k}={v}" for k, v in defs.items()]], f"configuring {cmake_dir.name}")
    run_checked(["cmake", "--build", build], f"building {cmake_dir.name}")


def c_call_times(setup: Setup, precision: str, tmp: Path, repeats: int) -> dict[str, float]:
    name = setup.arm.name
    model = tmp / f"model_{name}_{precision}"
    write(render(setup, all_exports(setup), precision), model)
    build = tmp / f"bench_{name}_{precision}"
    _build(BENCH_SOURCES, build, {"MODEL_DIR": model.resolve(), "MODEL_NAME": name})
    return json.loads(run_checked([build / "bench_model", repeats], "timing the generated C").stdout)


def python_call_times(setup: Setup, repeats: int) -> dict[str, dict[str, float]]:
    """The same CasADi functions called from Python: plain call and the buffer API."""
    arm = setup.arm
    fns = {"rnea": inverse_dynamics(arm), "mass_matrix": mass_matrix(arm),
           "forward_dynamics": forward_dynamics(arm), "controller_step": controller_step(arm, setup.controller)}
    rng = np.random.default_rng(1)
    result = {}
    for name, f in fns.items():
        args = [rng.uniform(-1, 1, f.nnz_in(i)) for i in range(f.n_in())]
        buffered = Buffered(f)
        result[name] = {"call_ns": median_ns(lambda: f(*args), repeats),
                        "buffer_ns": median_ns(lambda: buffered(*args), repeats)}
    return result


def closed_loop_speed(setup: Setup, tmp: Path) -> dict:
    loop = prepare_loop(setup, tmp / "loop")
    ref = loop.ref
    scen = loop.folder / "speed.scenario"
    write_scenario(scen, setup, RUNS[3], loop.x0)
    scen.write_text(scen.read_text() + "log_every = 100\n")
    sim_seconds = ref.t[-1] + setup.controller.control_period
    loops, totals = [], []
    for _ in range(5):
        printed = run_harness(loop.exe, loop.ref_csv, scen, loop.folder / "speed.csv")
        loop_s, total_s = map(float, re.search(r"loop ([\d.]+) s, total ([\d.]+) s", printed).groups())
        loops.append(loop_s)
        totals.append(total_s)
    fns = LoopFunctions.of(setup)
    t0 = time.perf_counter()
    simulate(setup, ref, RUNS[3], fns)
    py = time.perf_counter() - t0
    c, c_total = float(np.median(loops)), float(np.median(totals))
    return {"simulated_s": sim_seconds, "control_rate_hz": 1 / setup.controller.control_period,
            "c_loop_s": c, "c_total_s": c_total, "python_loop_s": py, "c_real_time_factor": sim_seconds / c,
            "c_real_time_factor_with_io": sim_seconds / c_total,
            "python_real_time_factor": sim_seconds / py, "c_over_python": py / c,
            "note": "the C loop excludes reading the reference CSV (done before the loop, in total); "
                    "it logs every 100th period; the Python loop logs every period"}


def generation_time(setup: Setup, tmp: Path) -> dict:
    arm = setup.arm
    t0 = time.perf_counter()
    files = render(setup, all_exports(setup))
    gen = time.perf_counter() - t0
    folder = tmp / f"gen_{arm.name}"
    write(files, folder)
    t0 = time.perf_counter()
    run_checked(["gcc", *C_FLAGS.split(), "-c", folder / f"{arm.name}.c", "-o", folder / "m.o"],
                "compiling the generated C")
    return {"arm": arm.name, "n": arm.n, "slices": arm.slices, "generate_s": gen,
            "compile_s": time.perf_counter() - t0, "c_bytes": len(files[f"{arm.name}.c"])}
