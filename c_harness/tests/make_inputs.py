"""Regenerate the committed ctest inputs: the first 200 reference rows of the default arm and
the extended SACD + observer scenario, and the scenarios the harness must refuse.
Run from the repository root:
    python c_harness/tests/make_inputs.py
"""
from pathlib import Path

import codegen
from codegen.simulation.closed_loop import RUNS, initial_plant_state
from codegen.simulation.harness_io import write_reference, write_scenario
from codegen.simulation.trajectory import Reference, reference

ROWS = 200
HERE = Path(__file__).resolve().parent
# ctest refusal cases (c_harness/CMakeLists.txt): file -> (line of short.scenario, its replacement)
REFUSED = {"trailing_text.scenario": ("control_period = 0.0001", "control_period = 0.0001junk"),
           "fractional_seed.scenario": ("plant_substeps = 1", "plant_substeps = 1\nseed = 12345.9")}


def main():
    setup = codegen.default_setup()
    ref = reference(setup)
    short = Reference(ref.t[:ROWS], ref.q[:ROWS], ref.qd[:ROWS], ref.qdd[:ROWS], ref.p[:ROWS])
    write_reference(HERE / "short_reference.csv", setup.arm, short)
    write_scenario(HERE / "short.scenario", setup, RUNS[3], initial_plant_state(setup, ref))
    text = (HERE / "short.scenario").read_text()
    for name, (line, replacement) in REFUSED.items():
        (HERE / name).write_text(text.replace(line + "\n", replacement + "\n", 1))


if __name__ == "__main__":
    main()
