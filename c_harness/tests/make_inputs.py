"""Regenerate the committed ctest inputs: the first 200 reference rows of the default arm and
the extended SACD + observer scenario. Run from the repository root:
    python c_harness/tests/make_inputs.py
"""
from pathlib import Path

import codegen
from codegen.simulation.closed_loop import RUNS, initial_plant_state
from codegen.simulation.harness_io import write_reference, write_scenario
from codegen.simulation.trajectory import Reference, reference

ROWS = 200
HERE = Path(__file__).resolve().parent


def main():
    setup = codegen.default_setup()
    ref = reference(setup)
    short = Reference(ref.t[:ROWS], ref.q[:ROWS], ref.qd[:ROWS], ref.qdd[:ROWS], ref.p[:ROWS])
    write_reference(HERE / "short_reference.csv", setup.arm, short)
    write_scenario(HERE / "short.scenario", setup, RUNS[3], initial_plant_state(setup, ref))


if __name__ == "__main__":
    main()
