"""Write the committed seed corpus of the fuzz targets (run from the repository root):
    python fuzz/make_corpus.py
Seeds: rest (all zero), exactly zero velocity at random postures, velocities that put a drag
slice or a link's axial flow exactly at the Reynolds threshold, subnormals, -0, huge values,
and controller inputs recorded from the closed loop. The harness readers' seeds: the committed
ctest scenario with and without every fault key, and the first rows of its reference table."""
import struct
from pathlib import Path

import numpy as np

import codegen
from codegen.model.fluid import threshold_speed
from codegen.simulation.closed_loop import RUNS, LoopFunctions, simulate
from codegen.simulation.trajectory import reference

HERE = Path(__file__).resolve().parent


def _write(folder: Path, name: str, values) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / name).write_bytes(struct.pack(f"<{len(values)}d", *[float(v) for v in values]))


FAULT_LINES = ("seed = 12345", "noise_x2 = 0.01", "noise_current = 0.001", "encoder_counts = 4096",
               "payload_mass = 0.5", "payload_time = 0.01", "friction_step2_time = 0.015",
               "friction_step2_scale = 2.0", "voltage_limit = 24.0", "stuck_start = 0.005", "stuck_periods = 3",
               "jitter = 0.5", "jitter_mean = 1", "log_every = 2", "p_star_table = 1")


def harness_corpus():
    tests = HERE.parent / "c_harness" / "tests"
    scenario, ref = HERE / "corpus" / "scenario", HERE / "corpus" / "reference"
    scenario.mkdir(parents=True, exist_ok=True)
    ref.mkdir(parents=True, exist_ok=True)
    text = (tests / "short.scenario").read_text()
    (scenario / "short").write_text(text)
    (scenario / "all_faults").write_text(text + "\n".join(FAULT_LINES) + "\n")
    lines = (tests / "short_reference.csv").read_text().splitlines(keepends=True)
    (ref / "header_only").write_text(lines[0])
    (ref / "three_rows").write_text("".join(lines[:4]))


def main():
    harness_corpus()
    setup = codegen.default_setup()
    arm, n = setup.arm, setup.arm.n
    rnea, ctrl = HERE / "corpus" / "rnea", HERE / "corpus" / "controller"
    rng = np.random.default_rng(0)
    _write(rnea, "rest", np.zeros(3 * n + 12))
    for k in range(3):
        _write(rnea, f"zero_velocity_{k}", [*rng.uniform(-3, 3, n), *np.zeros(n), *rng.uniform(-5, 5, n), *np.zeros(12)])
    for i, link in enumerate(arm.links):
        v_axial = threshold_speed(arm.fluid, link.length)
        v_slice = threshold_speed(arm.fluid, 2 * link.radius)
        qd = np.zeros(n)
        qd[i] = v_slice / (0.5 * link.length / arm.slices)   # innermost slice of a link at the threshold
        _write(rnea, f"threshold_slice_{i}", [*np.zeros(n), *qd, *np.zeros(n), *np.zeros(12)])
        _write(rnea, f"threshold_axial_{i}", [*np.zeros(n), *np.zeros(n), *np.zeros(n), v_axial, 0, 0, *np.zeros(9)])
    _write(rnea, "subnormal_negzero", [5e-324, -0.0, 2.2250738585072014e-308] * (n + 4))
    _write(rnea, "huge", [1e300, -1e300, 1e308] * (n + 4))
    ref = reference(setup)
    picks = set(range(0, len(ref.t), len(ref.t) // 6))
    seen = []

    def recorder(k, inputs, outputs):
        if k in picks:
            seen.append(np.concatenate([np.ravel(v) for v in inputs]))

    simulate(setup, ref, RUNS[3], LoopFunctions.of(setup), recorder)
    for k, v in enumerate(seen):
        _write(ctrl, f"closed_loop_{k}", v)
    _write(ctrl, "rest", np.zeros(9 * n + 4))
    _write(ctrl, "subnormal_negzero", [5e-324, -0.0] * ((9 * n + 4) // 2 + 1))


if __name__ == "__main__":
    main()
