"""The C harness in the loop, set up once for every command that needs it.

``prepare_loop`` computes the reference (first: an unreachable path writes nothing), generates
the model's C into the folder, asks the build (``codegen.build``: only the functions the programs
link, side by side, objects cached by content) for the harness programs, writes the reference
table, and reads it back, so that the Python reference and the C harness start from the same
doubles. ``build_harness`` is the CMake build of c_harness/ against a generated folder, for what the
build module does not make (other flags, a PLC controller in the loop).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..description.settings import Setup
from ..export.catalog import all_exports
from ..export.finite import check_finite
from ..export.render import c_context, render, render_units, write
from .. import build
from ..paths import C_HARNESS
from ..progress import QUIET, Progress
from ..tools import require, run, run_checked
from .closed_loop import Run, initial_plant_state
from .faults import NONE, Faults
from .harness_io import read_log, read_reference, write_reference, write_scenario
from .trajectory import Reference, reference


def build_harness(model_dir: Path, name: str, build_dir: Path, flags: str = "", build_type: str = "Release",
                  st_shim: Path | None = None, st_includes: tuple[Path, ...] = (), harness: Path = C_HARNESS) -> Path:
    """Configure and build c_harness/ (or another copy of it, ``harness``) against a generated model
    folder; returns the executable. ``st_shim``: run a matiec-compiled PLC controller in the loop
    instead of the C one."""
    require("cmake", "gcc")
    options = [f"-DCMAKE_C_FLAGS={flags}", f"-DCMAKE_EXE_LINKER_FLAGS={flags}"] if flags else []
    if st_shim is not None:
        options += [f"-DST_SHIM={Path(st_shim).resolve()}", "-DST_INCLUDES=" + ";".join(str(Path(p).resolve())
                                                                                       for p in st_includes)]
    run_checked(["cmake", "-S", harness, "-B", build_dir, f"-DCMAKE_BUILD_TYPE={build_type}",
                 f"-DMODEL_DIR={Path(model_dir).resolve()}", f"-DMODEL_NAME={name}", *options],
                "configuring the harness")
    run_checked(["cmake", "--build", build_dir, "--parallel", "2"], "building the harness")
    return Path(build_dir) / "uwharness"


def run_harness(exe: Path, ref_csv: Path, scenario: Path, out: Path) -> str:
    """Run the C harness; returns what it printed (its loop and total times)."""
    proc = run([exe, ref_csv, scenario, out])
    if proc.returncode != 0:
        raise RuntimeError(f"harness run {Path(scenario).name} failed (exit {proc.returncode}): {proc.stderr.strip()}")
    return proc.stdout


@dataclass(frozen=True)
class Loop:
    """A built harness with its reference table, ready to run scenarios."""
    setup: Setup
    folder: Path          # where scenarios, logs, the model and the build live
    exe: Path
    ref_csv: Path
    ref: Reference        # as read back from ref_csv
    x0: np.ndarray        # initial plant state

    def run_c(self, run_: Run, stem: str, faults: Faults = NONE, extra: str = "", p=None, plant_p=None,
              x0=None) -> np.ndarray:
        """One scenario in the C harness; returns its log (also left in ``stem``.csv). ``p``,
        ``plant_p``, ``x0``: as ``simulate``'s (default nominal; x0 the loop's)."""
        scenario = self.folder / f"{stem}.scenario"
        write_scenario(scenario, self.setup, run_, self.x0 if x0 is None else x0, faults, p, plant_p)
        if extra:
            scenario.write_text(scenario.read_text() + extra)
        run_harness(self.exe, self.ref_csv, scenario, self.folder / f"{stem}.csv")
        return read_log(self.folder / f"{stem}.csv")[1]


def prepare_loop(setup: Setup, folder: Path, progress: Progress = QUIET, precision: str = "double",
                 trajectory=None, programs: tuple[str, ...] = (), model: Path | None = None,
                 build_type: str = "Release") -> Loop:
    """``trajectory``: a trajectory file (simulation.trajectory.load_trajectory); default: the paper's path.
    ``programs``: what to build (``build.PROGRAMS``; default uwharness and libuwh.so, and uwhang for an
    arm with a vehicle); ``Loop.exe`` is uwharness (or the first one built), the others beside it.
    ``model``: a generated C folder of the arm to build uwharness against as it is (``check``: the
    committed folder, which may differ from a fresh generation), with CMake (``build_type`` its
    CMAKE_BUILD_TYPE); default: generate one in ``folder`` and ask ``codegen.build`` for the programs."""
    progress("reference trajectory" + (f" from {trajectory}" if trajectory else " (the paper's path, by IK)"))
    ref = reference(setup, trajectory)
    folder = Path(folder)
    name = setup.arm.name
    if model is None:
        exports = all_exports(setup)
        check_finite(setup, exports)                 # before anything is written
        folder.mkdir(parents=True, exist_ok=True)
        model = folder / "generated" / (name if precision == "double" else f"{name}_{precision}")
        progress(f"generating C for {name} into {model}")
        context = c_context(setup, exports, precision)
        write(render(setup, exports, precision, context), model)
        programs = programs or (("uwharness", "libuwh.so") + (("uwhang",) if setup.vehicle is not None else ()))
        progress(f"building the C harness ({', '.join(programs)})")
        built, report = build.build(name, render_units(setup, context), folder / f"build_{precision}", programs)
        progress(f"  {report.line()}")
        exe = built.get("uwharness", next(iter(built.values())))
    else:
        folder.mkdir(parents=True, exist_ok=True)
        progress(f"building the C harness against {model} (CMake)")
        exe = build_harness(model, name, (folder / f"build_{precision}").resolve(), build_type=build_type)
    ref_csv = folder / "reference.csv"
    write_reference(ref_csv, setup.arm, ref)
    ref = read_reference(ref_csv)
    return Loop(setup, folder, exe, ref_csv, ref, initial_plant_state(setup, ref))
