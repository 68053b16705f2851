"""Accuracy versus cost of the transverse drag integral along one link of the default arm (the
forearm): the closed form and the paper's midpoint slices N = 10 / 40 / 200, relative error of the
drag force and moment against a converged split Gauss-Legendre integral over random link states
(codegen/perf/drag_accuracy.py: generic, zero crossing, tiny, moderate and huge rotation, near the
switch), in double (CasADi) and in single precision (the emitted float C).
    python bench/drag_accuracy.py [SAMPLES_PER_CASE]"""
import sys

from codegen.perf.drag_accuracy import CASES, accuracy_table


def main(samples: int = 300) -> None:
    rows = accuracy_table(samples)
    print(f"{samples} states x {len(CASES)} cases; ops: one link's whole drag wrench (axial, spin, transverse)")
    print("| method | max rel. error | median rel. error | worst case | max rel. error, float C | sqrt | log | ops |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['method']} | {r['max_rel_error']:.1e} | {r['median_rel_error']:.1e} | {r['worst_case']} | "
              f"{r['max_rel_error_float']:.1e} | {r['sqrt']} | {r['log']} | {r['ops']} |")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 300)
