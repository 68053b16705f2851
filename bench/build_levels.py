"""What each generated file of the harness costs to compile, and what its optimisation level buys at
run time: the choice behind codegen.build.OPT_LEVEL.

    PYTHONPATH=. python bench/build_levels.py [--arm default|pr2|ur10] [--runs 8] [--rounds 3]

1. Every translation unit libuwh.so links, compiled alone (one at a time, so that the figures do not
   share the cores) at -O1, -O2 and -O3 under /usr/bin/time: seconds and the compiler's peak memory.
2. libuwh.so built with the generated files at each level (the harness's own files at -O3), the same
   closed-loop runs (the nominal scenario in the four modes, ``--runs`` times) through each, the
   builds alternated over ``--rounds`` rounds: ms per run (median of the rounds). Also the chosen
   levels (OPT_LEVEL). Writes results/build_levels_ARM.json; the load average is recorded.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from arms import ARMS, setup_of  # noqa: E402
from codegen import build  # noqa: E402
from codegen.campaign import library  # noqa: E402
from codegen.export.catalog import all_exports  # noqa: E402
from codegen.export.render import c_context, render_units  # noqa: E402
from codegen.simulation.closed_loop import RUNS, initial_plant_state  # noqa: E402
from codegen.simulation.faults import NONE  # noqa: E402
from codegen.simulation.trajectory import reference  # noqa: E402

LEVELS = ("-O1", "-O2", "-O3")


def compile_alone(job: build.Job, level: str, out: Path) -> dict:
    flags = tuple(level if f.startswith("-O") else f for f in job.flags)
    cmd = build.Job(job.label, job.source, flags, job.includes, "").command(out)
    proc = subprocess.run(["/usr/bin/time", "-f", "%e %M", *map(str, cmd)], capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr)
    seconds, kb = proc.stderr.strip().splitlines()[-1].split()
    return {"s": float(seconds), "peak_MB": int(kb) / 1024}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arm", choices=ARMS, default="default")
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    setup, trajectory = setup_of(args.arm)
    name = setup.arm.name
    units = render_units(setup, c_context(setup, all_exports(setup)))
    result = {"command": f"PYTHONPATH=. python bench/build_levels.py --arm {args.arm} --runs {args.runs} "
                         f"--rounds {args.rounds}", "arm": name, "date": time.strftime("%Y-%m-%d"),
              "load_average_start": os.getloadavg(), "compile": {}, "ms_per_run": {}}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        src = build.sources(name, units, tmp)
        jobs = build.plan(name, units, src, ("libuwh.so",))
        for job in jobs:
            if job.label.startswith(name + "_"):
                result["compile"][job.label] = {lv: compile_alone(job, lv, tmp / "x.o") for lv in LEVELS}
                print(job.label, result["compile"][job.label], flush=True)
        generated = [j.label.removeprefix(name + "_").removesuffix(".c") for j in jobs if j.label.startswith(name + "_")]
        configs = {f"all {lv}": {fn: lv for fn in generated} for lv in LEVELS}
        configs["chosen (OPT_LEVEL)"] = {}
        os.environ[build.CACHE_ENV] = str(tmp / "cache")
        libs = {}
        for label, levels in configs.items():
            built, _ = build.build(name, units, tmp / label.replace(" ", "_").replace("(", "").replace(")", ""),
                                   ("libuwh.so",), levels=levels)
            libs[label] = library.load(str(built["libuwh.so"]))
        ref = reference(setup, trajectory)
        x0 = initial_plant_state(setup, ref)
        matrix = ref.matrix()
        times = {label: [] for label in libs}
        for _ in range(args.rounds):
            for label, lib in libs.items():
                start = time.perf_counter()
                for _ in range(args.runs):
                    for run in RUNS:
                        lib.run(matrix, setup, run, x0, NONE)
                times[label].append(1e3 * (time.perf_counter() - start) / (args.runs * len(RUNS)))
        result["ms_per_run"] = {k: float(np.median(v)) for k, v in times.items()}
        result["periods_per_run"] = len(matrix)
    result["load_average_end"] = os.getloadavg()
    out = ROOT / "results" / f"build_levels_{args.arm}.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result["ms_per_run"], indent=2))


if __name__ == "__main__":
    main()
