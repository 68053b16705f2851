"""Campaign runs per second on one core, an older checkout against this one, measured alternately in
one session (the machine is shared: the ratio is the figure, the absolute rates move with the load).

    PYTHONPATH=. python bench/campaign_before_after.py BEFORE_TREE [--arm default|pr2|ur10] [--draws 10]
        [--rounds 3] [--out results/campaign_before_after_ARM.json]

BEFORE_TREE: an export of the older commit (``git archive COMMIT | tar -x -C DIR``). Each round runs,
for each tree in turn, a child process with that tree's codegen which builds the campaign's harness
(its own way: CMake before the build module; the library is reused by the next rounds: FOLDER/library.json
names it, and may name one built before, e.g. by bench/campaign_scaling.py, for the same arm and spec) and runs the
same rows through that tree's ``engine.run_batch`` in the process, as a Dask worker does: the
campaign of the built-in arm (examples/campaigns/puma3_robustness.toml), or for a URDF arm the
built-in tune spec along its trajectory in the four modes; ``--draws`` draws x 4 modes. The child
also checks that both trees' summaries (max, median error) are the same runs: it prints them and the
parent compares. The load average is recorded per round.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def child(arm: str, folder: Path, draws: int) -> None:
    """In a tree's interpreter: build (or reuse) and time the rows; prints one JSON line."""
    sys.path.insert(1, str(HERE))
    import numpy as np
    from arms import setup_of
    from campaign_scaling import SPEC, tune_spec
    from codegen.campaign import engine
    from codegen.campaign.spec import read_spec, spec_setup
    from codegen.simulation.harness import prepare_loop
    setup, trajectory = setup_of(arm)
    folder.mkdir(parents=True, exist_ok=True)
    spec = read_spec(SPEC if arm == "default" else tune_spec(folder, trajectory), setup, draws)
    built = spec_setup(setup, spec.params, *([spec.step_for(setup)] if hasattr(spec, "step_for") else []))  # older trees: none
    start, ready = time.perf_counter(), folder / "library.json"
    if ready.is_file():          # built in an earlier round (CMake would rebuild the rewritten sources)
        from codegen.simulation.closed_loop import initial_plant_state
        from codegen.simulation.harness_io import read_reference, write_reference
        from codegen.simulation.trajectory import reference
        write_reference(folder / "check.csv", built.arm, reference(built, spec.trajectory))
        ref = read_reference(folder / "check.csv")
        library, x0 = json.loads(ready.read_text())["library"], initial_plant_state(built, ref)
    else:
        loop = prepare_loop(built, folder, trajectory=spec.trajectory)
        ref, library, x0 = loop.ref, str(loop.exe.parent / "libuwh.so"), loop.x0
        ready.write_text(json.dumps({"library": library}))
    build_s = time.perf_counter() - start
    np.save(folder / "reference.npy", engine.cut_reference(ref.matrix(), spec.duration))
    ctx = engine.Context(library, str(folder / "reference.npy"), built, tuple(float(v) for v in x0))
    rows = engine.plan(spec)
    engine.run_batch(ctx, rows[:1])                  # load the library, warm the caches
    start = time.perf_counter()
    out = engine.run_batch(ctx, rows)
    seconds = time.perf_counter() - start
    print(json.dumps({"runs": len(rows), "s": seconds, "build_s": build_s,
                      "max_mm": [r["max_mm"] for r in out], "median_mm": [r["median_mm"] for r in out]}))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before", nargs="?")
    ap.add_argument("--arm", default="default")
    ap.add_argument("--draws", type=int, default=10)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--out")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.arm, Path(args.child), args.draws)
        return
    import numpy as np
    work = ROOT / "results" / f"campaign_before_after_{args.arm}"
    trees = {"before": Path(args.before).resolve(), "after": ROOT}
    rounds = {k: [] for k in trees}
    loads, summaries = [], {}
    for _ in range(args.rounds):
        loads.append(os.getloadavg()[0])
        for label, tree in trees.items():
            env = {**os.environ, "PYTHONPATH": str(tree)}
            proc = subprocess.run([sys.executable, str(HERE / "campaign_before_after.py"), "--child", str(work / label), "--arm", args.arm,
                                   "--draws", str(args.draws)], env=env, capture_output=True, text=True, cwd=tree)
            if proc.returncode != 0:
                raise SystemExit(f"{label}: {proc.stderr[-2000:]}")
            result = json.loads(proc.stdout.strip().splitlines()[-1])
            rounds[label].append(result["runs"] / result["s"])
            summaries[label] = result
    same = summaries["before"]["max_mm"] == summaries["after"]["max_mm"]
    close = float(np.max(np.abs(np.array(summaries["before"]["max_mm"]) - np.array(summaries["after"]["max_mm"]))))
    rate = {k: float(np.median(v)) for k, v in rounds.items()}
    result = {"command": f"PYTHONPATH=. python bench/campaign_before_after.py {args.before} --arm {args.arm} "
                         f"--draws {args.draws} --rounds {args.rounds}",
              "arm": args.arm, "runs": summaries["after"]["runs"], "date": time.strftime("%Y-%m-%d %H:%M"),
              "runs_per_s_one_core": rate, "rounds": rounds, "after_over_before": rate["after"] / rate["before"],
              "max_mm_identical": same, "max_mm_largest_difference": close, "load_average_1min_per_round": loads}
    out = Path(args.out) if args.out else ROOT / "results" / f"campaign_before_after_{args.arm}.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
