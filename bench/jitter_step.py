"""The jitter step of campaigns and tuning: "mean" (one plant step of the period with the period's mean
voltage) against "split" (the late part and the rest, two plant steps): closed-loop runs per second
on one core, the two alternated in one process, and how far apart the runs' max errors are.

    PYTHONPATH=. python bench/jitter_step.py [--arm default|pr2|ur10] [--draws 50] [--rounds 3]
        [--plant-integrator rk3|heun|...] [--out FILE]

The built-in arm runs examples/campaigns/puma3_robustness.toml, a URDF arm the built-in tune spec along
its example trajectory, both in the four modes (draws x 4 runs), through libuwh as a campaign task
does; ``--plant-integrator``: the arm file's ``[scenario] plant_integrator`` for both (default the
file's, rk3). Writes results/jitter_step_ARM_INTEGRATOR.json (the load average recorded per round).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(1, str(HERE))

from arms import ARMS, setup_of  # noqa: E402
from campaign_scaling import SPEC, tune_spec  # noqa: E402
from codegen.campaign import engine, library  # noqa: E402
from codegen.campaign.spec import mode_run, read_spec, runtime_values, scenario_values, spec_setup  # noqa: E402
from codegen.description.settings import JITTER_STEPS, PLANT_INTEGRATORS  # noqa: E402
from codegen.simulation.harness import prepare_loop  # noqa: E402


def runs(lib, ref, setup, rows, ctx) -> tuple[float, list[float]]:
    """The rows through the library; (seconds, max_mm per run)."""
    start, out = time.perf_counter(), []
    for row in rows:
        run_setup, faults = scenario_values(setup, row)
        p, plant_p = runtime_values(setup, row)
        result = lib.run(ref, run_setup, mode_run(row["mode"]), engine.initial_state(ctx, plant_p), faults, p, plant_p)
        out.append(result["max_mm"])
    return time.perf_counter() - start, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arm", choices=ARMS, default="default")
    ap.add_argument("--draws", type=int, default=50)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--plant-integrator", choices=PLANT_INTEGRATORS)
    ap.add_argument("--out")
    args = ap.parse_args()
    setup, trajectory = setup_of(args.arm)
    if args.plant_integrator:
        setup = replace(setup, scenario=replace(setup.scenario, plant_integrator=args.plant_integrator))
    folder = ROOT / "results" / f"jitter_step_{args.arm}_{setup.scenario.plant_integrator}"
    folder.mkdir(parents=True, exist_ok=True)
    spec = read_spec(SPEC if args.arm == "default" else tune_spec(folder, trajectory), setup, args.draws)
    built = spec_setup(setup, spec.params)
    loop = prepare_loop(built, folder, trajectory=spec.trajectory)
    lib = library.load(str(loop.exe.parent / library.LIBRARY_NAME))
    ref = engine.cut_reference(loop.ref.matrix(), spec.duration)
    ctx = engine.Context("", "", built, tuple(float(v) for v in loop.x0))
    rows = engine.plan(spec)
    steps = {s: replace(built, scenario=replace(built.scenario, jitter_step=s)) for s in JITTER_STEPS}
    runs(lib, ref, built, rows[:1], ctx)                                   # warm
    rates, errors, loads = {s: [] for s in steps}, {}, []
    for _ in range(args.rounds):
        loads.append(os.getloadavg()[0])
        for step, s_setup in steps.items():
            seconds, errors[step] = runs(lib, ref, s_setup, rows, ctx)
            rates[step].append(len(rows) / seconds)
    diff = np.abs(np.array(errors["mean"]) - np.array(errors["split"]))
    ratios = [m / s for m, s in zip(rates["mean"], rates["split"])]
    result = {"command": f"PYTHONPATH=. python bench/jitter_step.py --arm {args.arm} --draws {args.draws} "
                         f"--rounds {args.rounds}"
                         + (f" --plant-integrator {args.plant_integrator}" if args.plant_integrator else ""),
              "plant_integrator": setup.scenario.plant_integrator,
              "arm": args.arm, "runs": len(rows), "periods_per_run": len(ref), "date": time.strftime("%Y-%m-%d %H:%M"),
              "runs_per_s_one_core": {s: float(np.median(v)) for s, v in rates.items()}, "rounds": rates,
              "mean_over_split": float(np.median(ratios)),
              "max_mm_difference": {"max": float(diff.max()), "median": float(np.median(diff)),
                                    "run_of_max": int(diff.argmax()),
                                    "relative_max": float((diff / np.array(errors["split"])).max())},
              "load_average_1min_per_round": loads}
    out = Path(args.out) if args.out else ROOT / "results" / f"jitter_step_{args.arm}_{setup.scenario.plant_integrator}.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
