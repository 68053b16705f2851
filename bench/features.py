"""The long run of tests/test_features.py: many more draws of arms x options, each checked the same
way (generate -> finite code that compiles strictly; a short run with C = Python bit for bit; or a
refusal naming the field), with the statistics in docs/figures/features.json.

    python bench/features.py [--examples 100] [--seed 30] [--max-joints 7] [--out docs/figures/features.json]

Draws come from the same hypothesis strategy as the test, with a fixed seed (reproducible). A defect
found is recorded with its case (``Case`` fields) and the assertion's message; the script goes on.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import traceback
from collections import Counter
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tests"))

from hypothesis import HealthCheck, given, seed, settings  # noqa: E402
from hypothesis.configuration import set_hypothesis_home_dir  # noqa: E402

from feature_cases import cases, check  # noqa: E402


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--examples", type=int, default=100)
    parser.add_argument("--seed", type=int, default=30)
    parser.add_argument("--max-joints", type=int, default=7)
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "figures" / "features.json")
    args = parser.parse_args(argv)
    records = []
    t0 = time.time()
    set_hypothesis_home_dir(tempfile.mkdtemp(prefix="uw-hypothesis-"))

    @seed(args.seed)
    @settings(max_examples=args.examples, deadline=None, database=None, phases=("generate",),
              suppress_health_check=list(HealthCheck))
    @given(case=cases(args.max_joints))
    def draw(case):
        with tempfile.TemporaryDirectory() as tmp:
            try:
                outcome = check(case, Path(tmp))
            except AssertionError as exc:
                outcome = {"outcome": "defect", "message": str(exc)[:2000]}
            except Exception as exc:          # a crash is a defect too
                outcome = {"outcome": "defect", "message": "".join(traceback.format_exception_only(exc))[:2000]}
        records.append({"case": json.loads(case.label()), **outcome})
        print(f"{len(records):4d} {outcome['outcome']:9s} {case.label()} {outcome.get('seconds', outcome.get('message', ''))}",
              flush=True)
    draw()
    summary = {"command": " ".join(["python bench/features.py", *(argv or sys.argv[1:])]),
               "drawn": len(records), "wall_s": round(time.time() - t0),
               "outcomes": dict(Counter(r["outcome"] for r in records)),
               "refused_by": dict(Counter(r["message"] for r in records if r["outcome"] == "refused")),
               "defects": [r for r in records if r["outcome"] == "defect"],
               "cpu_s": {"median": _median([sum(r["seconds"].values()) for r in records if "seconds" in r]),
                         "max": max([sum(r["seconds"].values()) for r in records if "seconds" in r], default=0)},
               "cases": records}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(summary, indent=1) + "\n")
    print(json.dumps({k: v for k, v in summary.items() if k != "cases"}, indent=1))
    return 0


def _median(values: list[float]) -> float:
    values = sorted(values)
    return round(values[len(values) // 2], 1) if values else 0.0


if __name__ == "__main__":
    sys.exit(main())
