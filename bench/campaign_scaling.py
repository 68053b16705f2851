"""Campaign throughput on this machine: runs/s with 1 and 2 Dask workers (and per core), scaling
efficiency, and the per-run overhead against the bare harness (libuwh called in a loop in one
process, and the uwharness executable started once per run).

    PYTHONPATH=TREE python bench/campaign_scaling.py [--arm default|pr2|ur10] [--draws 100] [--exe-runs 40]
        [--rounds 1] [--out results/campaign_bench]

TREE: the checkout whose codegen is measured (``.``, or an older commit's export for a before/after).
Writes OUT/scaling.json (and prints it). The runs of the built-in arm are the example spec's
(examples/campaigns/puma3_robustness.toml, the whole 2.6 s path); those of a URDF arm (bench/arms.py)
the built-in tune spec's draws along its example trajectory in the four modes. Every configuration
runs the same closed loops. The machine may be shared: the 1-minute load average is recorded with
each figure; ``--rounds``: the 1- and 2-worker campaigns alternated that many times, each figure the
median of its rounds and the scaling the median of each round's own ratio (the two side by side in time).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(1, str(ROOT / "bench"))

from arms import ARMS, setup_of  # noqa: E402
import codegen  # noqa: E402
from codegen.campaign import library  # noqa: E402
from codegen.campaign.engine import Context, cut_reference, initial_state, plan, run_campaign  # noqa: E402
from codegen.campaign.spec import mode_run, read_spec, runtime_values, scenario_values, spec_setup  # noqa: E402
from codegen.campaign.tune import DEFAULT_SPEC  # noqa: E402
from codegen.simulation.harness import prepare_loop  # noqa: E402
from codegen.simulation.harness_io import write_scenario  # noqa: E402

SPEC = ROOT / "examples" / "campaigns" / "puma3_robustness.toml"


def tune_spec(out: Path, trajectory) -> Path:
    """The built-in tune spec along ``trajectory``, in the four modes."""
    path = out / "spec.toml"
    modes = 'modes = ["pid", "sacd", "sacd_observer", "extended_observer"]'
    path.write_text(DEFAULT_SPEC.replace('modes = ["extended_observer"]', modes)
                    + f"\n[scenario]\ntrajectory = {json.dumps(str(Path(trajectory).resolve()))}\n")
    return path


def bare_library(loop, spec, rows, setup) -> dict:
    """libuwh.run in a loop in this process: the floor a campaign run cannot beat."""
    lib = library.load(str(loop.exe.parent / library.LIBRARY_NAME))
    ref = cut_reference(loop.ref.matrix(), spec.duration)
    ctx = Context("", "", setup, tuple(float(v) for v in loop.x0))
    start = time.perf_counter()
    for row in rows:
        run_setup, faults = scenario_values(setup, row)
        p, plant_p = runtime_values(setup, row)
        lib.run(ref, run_setup, mode_run(row["mode"]), initial_state(ctx, plant_p), faults, p, plant_p)
    seconds = time.perf_counter() - start
    return {"runs": len(rows), "s": seconds, "per_run_ms": 1e3 * seconds / len(rows), "runs_per_s": len(rows) / seconds,
            "load_average_1min": os.getloadavg()[0]}


def bare_executable(loop, rows, setup, folder: Path) -> dict:
    """uwharness once per run: scenario file written, reference CSV read, log CSV written."""
    start = time.perf_counter()
    for row in rows:
        run_setup, faults = scenario_values(setup, row)
        scenario = folder / f"r{row['run']}.scenario"
        write_scenario(scenario, run_setup, mode_run(row["mode"]), loop.x0, faults)
        log = folder / f"r{row['run']}.csv"
        subprocess.run([str(loop.exe), str(loop.ref_csv), str(scenario), str(log)], capture_output=True, check=False)
        log.unlink(missing_ok=True)        # 12 MB each; writing it is part of the executable's cost
    seconds = time.perf_counter() - start
    return {"runs": len(rows), "s": seconds, "per_run_ms": 1e3 * seconds / len(rows), "runs_per_s": len(rows) / seconds,
            "load_average_1min": os.getloadavg()[0]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=100, help="parameter draws (x 4 modes = runs per configuration)")
    ap.add_argument("--exe-runs", type=int, default=40, help="runs of the executable, one process each")
    ap.add_argument("--arm", choices=ARMS, default="default")
    ap.add_argument("--rounds", type=int, default=1, help="1- and 2-worker campaigns alternated this many times")
    ap.add_argument("--out", default="results/campaign_bench")
    args = ap.parse_args()
    if args.rounds < 1:
        ap.error("--rounds: at least 1")
    out = Path(args.out)
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    setup, trajectory = setup_of(args.arm)
    spec_path = SPEC if args.arm == "default" else tune_spec(out, trajectory)
    spec = read_spec(spec_path, setup, args.draws)
    rows = plan(spec)
    command = (f"PYTHONPATH=TREE python bench/campaign_scaling.py --arm {args.arm} --draws {args.draws} "
               f"--exe-runs {args.exe_runs}" + (f" --rounds {args.rounds}" if args.rounds > 1 else ""))
    result = {"command": command, "tree": str(Path(codegen.__file__).resolve().parent.parent), "arm": setup.arm.name,
              "spec": str(SPEC.relative_to(ROOT)) if args.arm == "default" else "the built-in tune spec, 4 modes",
              "runs": len(rows), "cpu": platform.processor() or platform.machine(),
              "cores": os.cpu_count(), "date": time.strftime("%Y-%m-%d", time.gmtime())}
    rates = {1: [], 2: []}
    for k in range(args.rounds):
        for workers in (1, 2):
            folder = out / f"workers_{workers}"
            if folder.exists():
                shutil.rmtree(folder)              # a fresh campaign each round, not a resume
            run_campaign(setup, spec, folder, workers=workers)
            result[f"workers_{workers}"] = timing = json.loads((folder / "timing.json").read_text())
            rates[workers].append(timing["runs_per_s"])
            print(f"round {k + 1}: {workers} worker(s): {timing['runs_per_s']:.2f} runs/s", flush=True)
    for workers in (1, 2):
        timing = result[f"workers_{workers}"]
        timing["runs_per_s_rounds"] = rates[workers]
        timing["runs_per_s"] = float(np.median(rates[workers]))
        timing["runs_per_s_per_core"] = timing["runs_per_s"] / min(workers, os.cpu_count() or 1)
    setup = spec_setup(setup, spec.params, spec.step_for(setup))
    loop = prepare_loop(setup, out / "bare", trajectory=trajectory)
    result["bare_library"] = bare_library(loop, spec, rows, setup)
    exe_rows = rows[:args.exe_runs]
    if spec.duration is None:
        result["bare_executable"] = bare_executable(loop, exe_rows, setup, out / "bare")
    one, two, bare = result["workers_1"], result["workers_2"], result["bare_library"]
    result["scaling_efficiency_2_workers"] = float(np.median([b / (2 * a) for a, b in zip(rates[1], rates[2])]))
    result["overhead_per_run_ms_1_worker"] = 1e3 / one["runs_per_s"] - bare["per_run_ms"]
    result["overhead_fraction_1_worker"] = result["overhead_per_run_ms_1_worker"] / bare["per_run_ms"]
    import pyarrow.parquet as pq
    wall = pq.read_table(out / "workers_1" / "campaign.parquet", columns=["wall_s"]).column("wall_s").to_numpy()
    result["library_call_in_worker_median_ms"] = 1e3 * float(np.median(wall))
    (out / "scaling.json").write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
