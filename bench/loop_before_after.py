"""Closed-loop real-time factor of the C harness at an earlier commit against the working tree,
measured alternately in one run: each side's harness (its c_harness/ and generated/NAME of the
default arm) on the default scenario's full reference (extended SACD + observers, 2.6 s at 10 kHz,
logging every 100th period). The reference trajectory is the same in both; each side gets its own
arm fingerprint and initial state. A third row runs the working tree with its P* from a table made
before the loop (``p_star_table = 1``, controller_law each period): its loop time excludes making
the table, its total time includes it.
    python bench/loop_before_after.py COMMIT [ROUNDS]"""
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from codegen.description.load import default_setup
from codegen.simulation.closed_loop import RUNS, initial_plant_state
from codegen.simulation.harness import build_harness
from codegen.simulation.harness_io import read_reference, scenario_text, write_reference
from codegen.simulation.trajectory import reference

REPO = Path(__file__).resolve().parent.parent
NAME = "puma3"


def sha_of(model: Path) -> str:
    return re.search(r'_ARM_SHA256 "([0-9a-f]+)"', (model / f"{NAME}.h").read_text()).group(1)


def loop_seconds(exe: Path, ref_csv: Path, scenario: Path, out: Path) -> tuple[float, float]:
    """(loop, total) seconds as the harness prints them."""
    printed = subprocess.run([str(exe), str(ref_csv), str(scenario), str(out)], check=True, capture_output=True,
                             text=True).stdout
    loop, total = re.search(r"loop ([\d.]+) s, total ([\d.]+) s", printed).groups()
    return float(loop), float(total)


def main(commit: str, rounds: int = 5) -> None:
    setup = default_setup()
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        archive = subprocess.run(["git", "-C", str(REPO), "archive", commit, "c_harness", f"generated/{NAME}"],
                                 check=True, capture_output=True).stdout
        (tmp / "before").mkdir()
        subprocess.run(["tar", "-x", "-C", str(tmp / "before")], input=archive, check=True)
        ref_csv = tmp / "reference.csv"
        write_reference(ref_csv, setup.arm, reference(setup))
        ref = read_reference(ref_csv)
        x0 = initial_plant_state(setup, ref)
        sides = {}
        for side, harness, model in (("before", tmp / "before" / "c_harness", tmp / "before" / "generated" / NAME),
                                     ("after", REPO / "c_harness", REPO / "generated" / NAME)):
            exe = build_harness(model, NAME, tmp / f"build_{side}", harness=harness)
            text = scenario_text(setup, RUNS[3], x0).replace(setup.arm.sha256, sha_of(model)) + "log_every = 100\n"
            (tmp / f"{side}.scenario").write_text(text)
            sides[side] = exe
        (tmp / "after_table.scenario").write_text((tmp / "after.scenario").read_text() + "p_star_table = 1\n")
        sides["after_table"] = sides["after"]
        times = {k: [] for k in sides}
        for _ in range(rounds):
            for side, exe in sides.items():
                times[side].append(loop_seconds(exe, ref_csv, tmp / f"{side}.scenario", tmp / f"{side}.csv"))
    simulated = ref.t[-1] + setup.controller.control_period
    for side, ts in times.items():
        loop, total = np.median([t[0] for t in ts]), np.median([t[1] for t in ts])
        print(f"{side:11s} loop {loop:.3f} s (total {total:.3f} s) for {simulated:.4f} s simulated: "
              f"{simulated / loop:.0f}x real time ({simulated / total:.0f}x with the total)")
    for side in ("after", "after_table"):
        ratio = np.median([a[0] / b[0] for a, b in zip(times[side], times["before"])])
        print(f"{side} / before loop time (median of per-round ratios): {ratio:.2f}")


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 5)
