"""What runtime parameters cost: the default arm baked against the same arm with
``[parameters] runtime = ["fluid", "drive"]``, measured in one run.

    python bench/runtime_parameters.py [ROUNDS] [--out FILE]

Host: per-call ns of controller_step and plant_step (bench/bench_model.c, gcc -O2 -fno-math-errno),
both builds timed alternately in each round, ratio per round, median of the ratios. Cortex-M4F
(float, arm-none-eabi-gcc -O2): flash of each function compiled alone, and the emulated instructions
of one controller_step (QEMU, 200 recorded calls). Ops: CasADi's instruction counts by kind, which
show where the time goes (constants that no longer fold). Writes a JSON file (default
docs/figures/runtime_parameters.json).
"""
import argparse
import json
import sys
import tempfile
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

import codegen  # noqa: E402
from codegen.description.parameters import expand  # noqa: E402
from codegen.embedded.costs import firmware_run, function_costs  # noqa: E402
from codegen.embedded.vectors import record_vectors  # noqa: E402
from codegen.export.catalog import all_exports  # noqa: E402
from codegen.export.opcount import op_counts  # noqa: E402
from codegen.perf.timing import c_call_times  # noqa: E402
from codegen.simulation.trajectory import reference  # noqa: E402

TIMED = ("controller_step", "plant_step")
VECTORS = 200


def runtime_setup(setup, selectors=("fluid", "drive")):
    names, errors = expand(selectors, setup.arm.n, setup.arm.has_fluid)
    assert not errors, errors
    return replace(setup, arm=replace(setup.arm, runtime=names))


def measure(rounds: int) -> dict:
    warnings.simplefilter("ignore")
    setups = {"baked": codegen.default_setup()}
    setups["runtime"] = runtime_setup(setups["baked"])
    out = {"setting": 'default arm, runtime = ["fluid", "drive"] against baked', "rounds": rounds}
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        times = {k: [] for k in setups}
        for _ in range(rounds):
            for k, s in setups.items():
                times[k].append(c_call_times(s, "double", tmp / k, 11))
        out["host_ns"] = {k: {f: float(np.median([r[f] for r in times[k]])) for f in TIMED} for k in setups}
        out["host_ratio"] = {f: float(np.median([r[f] / b[f] for b, r in zip(times["baked"], times["runtime"])]))
                             for f in TIMED}
        costs = {k: function_costs(s, "float", tmp / f"m4f_{k}") for k, s in setups.items()}
        name = setups["baked"].arm.name
        out["m4f_flash_bytes"] = {k: {f: costs[k][f"{name}_{f}"]["flash_bytes"] for f in TIMED} for k in setups}
        out["m4f_flash_ratio"] = {f: out["m4f_flash_bytes"]["runtime"][f] / out["m4f_flash_bytes"]["baked"][f]
                                  for f in TIMED}
        ref = reference(setups["baked"])
        insns = {}
        for k, s in setups.items():
            run = firmware_run(s, "float", record_vectors(s, ref, VECTORS), tmp / f"fw_{k}")
            insns[k] = run["controller_step_instructions"]
        out["m4f_controller_step_instructions"] = insns
        out["m4f_instruction_ratio"] = insns["runtime"] / insns["baked"]
    out["ops"] = {k: {f: op_counts(next(e.function for e in all_exports(s) if e.function.name() == f"{name}_{f}"))
                      for f in TIMED} for k, s in setups.items()}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("rounds", nargs="?", type=int, default=5)
    parser.add_argument("--out", default=str(REPO / "docs" / "figures" / "runtime_parameters.json"))
    args = parser.parse_args()
    result = measure(args.rounds)
    Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    for f in TIMED:
        print(f"{f:16s} host {result['host_ns']['baked'][f]:8.1f} -> {result['host_ns']['runtime'][f]:8.1f} ns "
              f"(x{result['host_ratio'][f]:.3f});  M4F float flash {result['m4f_flash_bytes']['baked'][f]} -> "
              f"{result['m4f_flash_bytes']['runtime'][f]} B (x{result['m4f_flash_ratio'][f]:.3f});  ops "
              f"{result['ops']['baked'][f]['total']} -> {result['ops']['runtime'][f]['total']}")
    i = result["m4f_controller_step_instructions"]
    print(f"M4F float controller_step: {i['baked']:.0f} -> {i['runtime']:.0f} emulated instructions "
          f"(x{result['m4f_instruction_ratio']:.3f}); wrote {args.out}")


if __name__ == "__main__":
    main()
