"""`python -m codegen run` from a cold build cache, an older checkout against this one, alternated:
wall time and the largest child's peak memory (the compiler's, /usr/bin/time -v), per round.

    PYTHONPATH=. python bench/run_before_after.py BEFORE_TREE [--arm default|pr2|ur10] [--rounds 2]
        [--out results/run_before_after_ARM.json]

BEFORE_TREE: an export of the older commit (``git archive COMMIT | tar -x -C DIR``); "-" runs this
checkout alone. Each run gets a new --out folder and (this checkout) a new, empty $UWCODEGEN_CACHE, so
every build is cold. The load average is recorded with each run (the machine may be shared).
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

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(1, str(HERE))

from arms import ARMS, arm_args  # noqa: E402


def timed_run(tree: Path, args: list[str], folder: Path) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree), "UWCODEGEN_CACHE": str(folder / "cache")}
    load = os.getloadavg()[0]
    proc = subprocess.run(["/usr/bin/time", "-v", sys.executable, "-m", "codegen", "run", *args, "--out",
                           str(folder / "out")], env=env, capture_output=True, text=True, cwd=tree)
    if proc.returncode != 0:
        raise SystemExit(f"{tree}: run failed: {proc.stderr[-2000:]}")
    wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): (\S+)", proc.stderr).group(1)
    seconds = sum(float(x) * 60 ** i for i, x in enumerate(reversed(wall.split(":"))))
    peak = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", proc.stderr).group(1))
    return {"wall_s": seconds, "peak_MB": peak / 1024, "load_average_1min": load,
            "max_mm": re.findall(r"^\w+\s+([\d.]+)\s", proc.stdout, flags=re.M)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before")
    ap.add_argument("--arm", choices=ARMS, default="default")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--out")
    args = ap.parse_args()
    trees = {"after": ROOT} if args.before == "-" else {"before": Path(args.before).resolve(), "after": ROOT}
    result = {"command": f"PYTHONPATH=. python bench/run_before_after.py {args.before} --arm {args.arm} "
                         f"--rounds {args.rounds}", "arm": args.arm, "date": time.strftime("%Y-%m-%d %H:%M"),
              "cores": os.cpu_count(), "runs": {k: [] for k in trees}}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            for label, tree in trees.items():
                folder = Path(tmp) / f"{label}_{r}"
                result["runs"][label].append(timed_run(tree, arm_args(args.arm), folder))
                print(label, result["runs"][label][-1], flush=True)
    out = Path(args.out) if args.out else ROOT / "results" / f"run_before_after_{args.arm}.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
