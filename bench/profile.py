"""Where the time of ``run``, of one campaign task and of one tuning trial goes, stage by stage.

    PYTHONPATH=TREE python bench/profile.py --arm default|pr2 [--label NAME] [--task-runs 20] [--trial-runs 50]

TREE is the checkout whose ``codegen`` is measured (this one, or an older commit's export: the script
uses only what both have, and this checkout's c_harness/ for the loop's own timers). From a cold
build cache. Stages:

- reference: the reference trajectory (``simulation.trajectory.reference``);
- generate: every function (``export.catalog.all_exports``), rendered and written;
- compile: the harness's build as the tree makes it (CMake before codegen.build existed, else the
  build module), wall time on the machine's cores, and each file's compiler seconds and peak memory
  (a compiler launcher, /usr/bin/time, inside that same build);
- harness start: uwharness's total minus its loop (reading the reference CSV, the scenario);
- the loop's parts, from a build with -DLOOP_PROFILE (c_harness/loop.c's timers, this checkout's):
  sensors and faults, controller, the gripper point and the logged row, the row's callback (uwharness:
  the CSV line = logging; libuwh: the statistics = summary), plant; per `run` (4 modes) and per task;
- the Python reference loop (``run`` runs it for each mode) and the comparison;
- a campaign task (``--task-runs`` runs of the built-in tune spec in the 4 modes through libuwh in
  this process: the runs, the Python around each call), Dask (a 1-worker LocalCluster's start and a
  task's round trip beyond its runs), one tuning trial (``--trial-runs`` runs of one mode, 10 per task)
  and Optuna (ask + tell of a TPE study, SQLite, at trial 200).
Writes results/profile_ARM_LABEL.json; the load average is recorded at the start and the end.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(1, str(HERE))

from arms import ARMS, arm_args, setup_of  # noqa: E402
import codegen  # noqa: E402
from codegen.campaign import engine, library  # noqa: E402
from codegen.campaign.spec import mode_run, read_spec, runtime_values, scenario_values, spec_setup  # noqa: E402
from codegen.campaign.tune import DEFAULT_SPEC  # noqa: E402
from codegen.export.catalog import all_exports  # noqa: E402
from codegen.export.render import render, write  # noqa: E402
from codegen.simulation.closed_loop import RUNS, LoopFunctions, initial_plant_state, simulate  # noqa: E402
from codegen.simulation.harness_io import read_log, read_reference, write_reference, write_scenario  # noqa: E402
from codegen.simulation.trajectory import reference  # noqa: E402

try:
    from codegen import build as build_module
except ImportError:                  # a tree from before the build module: CMake
    build_module = None

PARTS = ("sensors", "controller", "row", "callback", "plant")
TIMER = "/usr/bin/time"


def timed(f, *a, **k):
    start = time.perf_counter()
    out = f(*a, **k)
    return out, time.perf_counter() - start


def launcher(log: Path, compiler: str = "") -> Path:
    """A compiler launcher (CMake's: ``$@`` is the compiler and its arguments; else ``compiler``'s
    arguments) that appends 'file seconds peak_kB' per compile to ``log``."""
    script = log.with_suffix(".sh")
    script.write_text(f"#!/bin/sh\nfor a; do case \"$a\" in *.c) f=$a;; esac; done\n"
                      f"exec {TIMER} -a -o {log} -f \"$f %e %M\" {compiler} \"$@\"\n")
    script.chmod(0o755)
    return script


def per_file(log: Path) -> dict:
    files = {}
    for line in log.read_text().splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[0].endswith(".c"):
            files[Path(parts[0]).name] = {"s": float(parts[1]), "peak_MB": round(int(parts[2]) / 1024, 1)}
    return files


def build_cmake(model: Path, name: str, folder: Path) -> tuple[Path, float, dict]:
    """The tree's CMake build of c_harness/ (this checkout's, with the loop's timers)."""
    log = folder / "compile.log"
    folder.mkdir(parents=True, exist_ok=True)
    configure = ["cmake", "-S", ROOT / "c_harness", "-B", folder, "-DCMAKE_BUILD_TYPE=Release", f"-DMODEL_DIR={model}",
                 f"-DMODEL_NAME={name}", "-DCMAKE_C_FLAGS=-DLOOP_PROFILE", f"-DCMAKE_C_COMPILER_LAUNCHER={launcher(log)}"]
    subprocess.run([str(c) for c in configure], check=True, capture_output=True)
    _, seconds = timed(subprocess.run, ["cmake", "--build", str(folder), "--parallel", str(os.cpu_count())],
                       check=True, capture_output=True)
    return folder / "uwharness", seconds, per_file(log)


def build_units(setup, exports, name: str, folder: Path) -> tuple[Path, float, dict]:
    """The build module's build (cold cache), the loop's timers on; per file from a launcher."""
    from codegen.export.render import c_context, render_units
    os.environ[build_module.CACHE_ENV] = str(folder / "cache")
    log = folder / "compile.log"
    folder.mkdir(parents=True, exist_ok=True)
    units = render_units(setup, c_context(setup, exports))
    old_cc = build_module.CC
    build_module.CC = str(launcher(log, old_cc))     # the same commands, each under /usr/bin/time
    build_module.compiler_id.cache_clear()
    try:
        (built, report), seconds = timed(build_module.build, name, units, folder, ("uwharness", "libuwh.so"),
                                         harness_flags=("-DLOOP_PROFILE",))
    finally:
        build_module.CC = old_cc
    return built["uwharness"], seconds, per_file(log)


def loop_parts(out: str) -> dict:
    m = re.search(r"loop_profile " + " ".join(f"{p} ([\\d.]+)" for p in PARTS), out)
    return {p: float(v) for p, v in zip(PARTS, m.groups())}


def library_parts(lib) -> np.ndarray:
    import ctypes
    return np.array((ctypes.c_double * len(PARTS)).in_dll(lib.dll, "loop_profile")[:])


def tune_rows(setup, trajectory, runs: int, modes, tuning: bool) -> tuple:
    """The built-in tune spec's draws (the arm's trajectory) in ``modes``: (setup as built, rows)."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "spec.toml"
        traj = trajectory or ROOT / "examples" / "trajectories" / "puma3_line.toml"
        text = DEFAULT_SPEC.replace('modes = ["extended_observer"]', "modes = [" + ", ".join(f'"{m}"' for m in modes)
                                    + "]")
        path.write_text(text + f"\n[scenario]\ntrajectory = {json.dumps(str(Path(traj).resolve()))}\n")
        spec = read_spec(path, setup, runs)
    built = spec_setup(setup, spec.params, *([spec.step_for(setup)] if hasattr(spec, "step_for") else []))  # older trees: none
    if tuning:                          # as the tuner builds it: the controller's settings runtime
        from codegen.campaign.tune import SPACE
        from codegen.description.parameters import with_controller_runtime
        built = with_controller_runtime(built, tuple(SPACE))
    return spec, built, engine.plan(spec)


def lib_runs(lib, ref, setup, rows, ctx) -> float:
    """The rows through the library in this process, as engine.run_batch runs them; seconds."""
    start = time.perf_counter()
    for row in rows:
        s, faults = scenario_values(setup, row)
        p, plant_p = runtime_values(setup, row)
        lib.run(ref, s, mode_run(row["mode"]), engine.initial_state(ctx, plant_p), faults, p, plant_p)
    return time.perf_counter() - start


def task_profile(setup, trajectory, folder: Path, runs: int, modes, label: str, tuning: bool = False) -> dict:
    """One campaign task (or a trial's runs) through a libuwh with the loop's timers."""
    spec, built_setup, rows = tune_rows(setup, trajectory, runs, modes, tuning)
    rows = rows[:runs]
    ref = reference(built_setup, spec.trajectory)
    exports = all_exports(built_setup)
    model = folder / "generated" / built_setup.arm.name
    write(render(built_setup, exports), model)
    if build_module is None:
        exe, _, _ = build_cmake(model, built_setup.arm.name, folder / "build")
    else:
        exe, _, _ = build_units(built_setup, exports, built_setup.arm.name, folder / "build")
    lib = library.load(str(exe.parent / "libuwh.so"))
    ref_csv = folder / "reference.csv"
    write_reference(ref_csv, built_setup.arm, ref)
    back = read_reference(ref_csv)
    matrix = engine.cut_reference(back.matrix(), spec.duration)
    x0 = initial_plant_state(built_setup, back)
    ctx = engine.Context(str(exe.parent / "libuwh.so"), "", built_setup, tuple(float(v) for v in x0))
    lib_runs(lib, matrix, built_setup, rows[:1], ctx)              # warm
    before = library_parts(lib)
    seconds = lib_runs(lib, matrix, built_setup, rows, ctx)
    parts = library_parts(lib) - before
    split = {p: float(v) for p, v in zip(PARTS, parts)}
    split["summary"] = split.pop("callback")
    split["uwh_run beyond the loop + Python per run"] = seconds - float(parts.sum())
    return {"what": label, "runs": len(rows), "periods_per_run": len(matrix), "s": seconds,
            "ms_per_run": 1e3 * seconds / len(rows), "split_s": split}


def dask_overhead(task_s: float) -> dict:
    """A 1-worker LocalCluster's start, and a no-op task's round trip (what a task pays beyond its runs)."""
    connection, start_s = timed(engine.client_for, 1, None)
    try:
        client = connection.client
        client.submit(sum, [1], pure=False).result()
        trips = []
        for _ in range(20):
            _, s = timed(lambda: client.submit(sum, [1], pure=False).result())
            trips.append(s)
    finally:
        connection.close()
    return {"cluster_start_s": start_s, "task_round_trip_ms": 1e3 * float(np.median(trips))}


def optuna_cost(trials: int = 200) -> dict:
    """ask + tell of a seeded multivariate TPE study on SQLite, 6 log-scaled parameters, at ``trials``."""
    import optuna
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    with tempfile.TemporaryDirectory() as tmp:
        study = optuna.create_study(storage=f"sqlite:///{tmp}/t.db", direction="minimize",
                                    sampler=optuna.samplers.TPESampler(seed=0, multivariate=True))
        rng, times = np.random.default_rng(0), []
        for k in range(trials):
            start = time.perf_counter()
            trial = study.ask()
            x = [trial.suggest_float(f"x{i}", 0.1, 10.0, log=True) for i in range(6)]
            study.tell(trial, float(sum(np.log(x) ** 2) + rng.random()))
            if k >= trials - 10:
                times.append(time.perf_counter() - start)
    return {"ask_tell_ms_at_trial": trials, "ms": 1e3 * float(np.median(times))}


def run_profile(setup, trajectory, folder: Path) -> dict:
    name = setup.arm.name
    ref, ref_s = timed(reference, setup, trajectory)
    (exports, exports_s) = timed(all_exports, setup)
    model = folder / "generated" / name
    _, render_s = timed(lambda: write(render(setup, exports), model))
    if build_module is None:
        exe, build_s, files = build_cmake(model.resolve(), name, (folder / "build").resolve())
    else:
        exe, build_s, files = build_units(setup, exports, name, (folder / "build").resolve())
    ref_csv = folder / "reference.csv"
    write_reference(ref_csv, setup.arm, ref)
    back = read_reference(ref_csv)
    x0 = initial_plant_state(setup, back)
    parts, start_s, c_logs = {p: 0.0 for p in PARTS}, 0.0, {}
    for run in RUNS:
        scenario = folder / f"{run.name}.scenario"
        write_scenario(scenario, setup, run, x0)
        out = subprocess.run([str(exe), str(ref_csv), str(scenario), str(folder / f"{run.name}.csv")], check=True,
                             capture_output=True, text=True).stdout
        loop, total = map(float, re.search(r"loop ([\d.]+) s, total ([\d.]+) s", out).groups())
        start_s += total - loop
        for p, v in loop_parts(out).items():
            parts[p] += v
        c_logs[run.name] = read_log(folder / f"{run.name}.csv")[1]
    fns, fns_s = timed(LoopFunctions.of, setup)
    py_s, same = 0.0, True
    for run in RUNS:
        log, s = timed(simulate, setup, back, run, fns)
        py_s += s
        same &= bool(np.array_equal(c_logs[run.name], log))
    split = {"reference": ref_s, "generate (functions)": exports_s, "generate (render, write)": render_s,
             "compile (wall)": build_s, "harness start (4 runs)": start_s,
             **{f"C loop: {'logging (CSV)' if p == 'callback' else p} (4 runs)": v for p, v in parts.items()},
             "Python reference: functions": fns_s, "Python reference: 4 runs": py_s}
    return {"split_s": split, "compile_files": files, "c_equals_python": same}


def table(before: dict, after: dict) -> str:
    """The markdown rows of docs/performance.md's profile table: stage, before s, after s."""
    rows = []
    for key in dict.fromkeys([*before["run"]["split_s"], *after["run"]["split_s"]]):
        b, a = before["run"]["split_s"].get(key), after["run"]["split_s"].get(key)
        rows.append((f"`run`: {key}", b, a))
    for what in ("campaign_task", "tuning_trial"):
        for key in dict.fromkeys([*before[what]["split_s"], *after[what]["split_s"]]):
            rows.append((f"{what.replace('_', ' ')} ({after[what]['runs']} runs): {key}",
                         before[what]["split_s"].get(key), after[what]["split_s"].get(key)))
        rows.append((f"{what.replace('_', ' ')}: ms per run", before[what]["ms_per_run"], after[what]["ms_per_run"]))
    rows.append(("Dask: a 1-worker cluster's start", before["dask"]["cluster_start_s"], after["dask"]["cluster_start_s"]))
    rows.append(("Dask: a task's round trip, ms", before["dask"]["task_round_trip_ms"],
                 after["dask"]["task_round_trip_ms"]))
    rows.append(("Optuna: ask + tell at trial 200, ms", before["optuna"]["ms"], after["optuna"]["ms"]))

    def cell(v):
        return "" if v is None else f"{v:.3g}"
    lines = ["| stage | before, s | after, s |", "| --- | --- | --- |"]
    lines += [f"| {k} | {cell(b)} | {cell(a)} |" for k, b, a in rows]
    load = [f"{d['load_average_start'][0]:.1f}-{d['load_average_end'][0]:.1f}" for d in (before, after)]
    lines.append(f"| load average (1 min, start-end) | {load[0]} | {load[1]} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--table", nargs=2, metavar=("BEFORE.json", "AFTER.json"),
                    help="print the markdown table of two profiles and exit")
    ap.add_argument("--arm", choices=ARMS, default="default")
    ap.add_argument("--label", default="after")
    ap.add_argument("--task-runs", type=int, default=20)
    ap.add_argument("--trial-runs", type=int, default=50)
    args = ap.parse_args()
    if args.table:
        print(table(*(json.loads(Path(p).read_text()) for p in args.table)))
        return
    setup, trajectory = setup_of(args.arm)
    result = {"command": f"PYTHONPATH=TREE python bench/profile.py --arm {args.arm} --label {args.label} "
                         f"--task-runs {args.task_runs} --trial-runs {args.trial_runs}",
              "tree": str(Path(codegen.__file__).resolve().parent.parent), "arm": setup.arm.name,
              "arm_args": arm_args(args.arm), "date": time.strftime("%Y-%m-%d %H:%M"), "cores": os.cpu_count(),
              "load_average_start": os.getloadavg()}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        result["run"] = run_profile(setup, trajectory, tmp / "run")
        print(json.dumps(result["run"], indent=1), flush=True)
        modes = [r.name for r in RUNS]
        result["campaign_task"] = task_profile(setup, trajectory, tmp / "task", args.task_runs, modes,
                                               f"{args.task_runs} runs of the built-in tune spec in 4 modes")
        result["tuning_trial"] = task_profile(setup, trajectory, tmp / "trial", args.trial_runs, ["extended_observer"],
                                              f"{args.trial_runs} runs of the built-in tune spec, extended_observer",
                                              tuning=True)
        result["dask"] = dask_overhead(result["campaign_task"]["s"])
        result["optuna"] = optuna_cost()
    result["load_average_end"] = os.getloadavg()
    out = ROOT / "results" / f"profile_{args.arm}_{args.label}.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps({k: v for k, v in result.items() if k != "run"}, indent=1))


if __name__ == "__main__":
    main()
