"""Regenerate the committed ctest inputs: the first 200 reference rows of the default arm and
the extended SACD + observer scenario. Run from the repository root:
    python c_harness/tests/make_inputs.py
"""
from pathlib import Path

import codegen
from codegen.harness_io import write_reference, write_scenario
from codegen.simulate import RUNS, initial_plant_state
from codegen.trajectory import Reference, reference

ROWS = 200
HERE = Path(__file__).resolve().parent


def main():
    arm = codegen.default_arm()
    ref = reference(arm)
    short = Reference(ref.t[:ROWS], ref.q[:ROWS], ref.qd[:ROWS], ref.qdd[:ROWS], ref.p[:ROWS])
    write_reference(HERE / "short_reference.csv", arm, short)
    write_scenario(HERE / "short.scenario", arm, RUNS[3], initial_plant_state(arm, ref))


if __name__ == "__main__":
    main()
