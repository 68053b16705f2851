"""The PLC target checked with a real IEC 61131-3 compiler: matiec (``iec2c``, the compiler inside
Beremiz and OpenPLC) turns NAME.st into C; a generated driver compares every function block with
the C function of the same name, or times both; a shim puts the compiled NAME_controller block into
the C harness's closed loop.

matiec is found from ``UW_MATIEC`` (its install prefix: ``iec2c`` and ``lib/``) or ``iec2c`` on PATH.
"""
from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path


from ..description.parameters import entries
from ..description.settings import Setup
from ..export.catalog import all_exports
from ..export.render import environment, render, render_st, write
from ..export.st_emitter import st_name
from ..paths import BENCH_SOURCES, ToolMissing, UsageError
from ..tools import run_checked

VELOCITY_PORTS = ("qd", "v0", "w0", "dw0", "a0")
HOW_TO_GET = ("matiec (iec2c) not found: build it from the Beremiz project's matiec sources "
              "(autoreconf -i && ./configure && make; in a uwcodegen checkout: bash third_party/matiec/build.sh) "
              "and set UW_MATIEC to the folder holding iec2c and lib/")


@dataclass(frozen=True)
class Matiec:
    iec2c: Path
    lib: Path            # the standard library iec2c reads (-I), with C headers in lib/C


def find_matiec() -> Matiec:
    prefix = os.environ.get("UW_MATIEC")
    candidates = [Path(prefix)] if prefix else []
    if shutil.which("iec2c"):
        candidates.append(Path(shutil.which("iec2c")).resolve().parent)
    for folder in candidates:
        if (folder / "iec2c").exists() and (folder / "lib" / "C" / "iec_std_lib.h").exists():
            return Matiec(folder / "iec2c", folder / "lib")
    raise ToolMissing(HOW_TO_GET + (f" (UW_MATIEC={prefix} has no iec2c and lib/C)" if prefix else ""))


@dataclass(frozen=True)
class PlcBuild:
    """Generated C and ST of one arm and precision, and matiec's C of the ST."""
    setup: Setup
    exports: tuple
    precision: str
    c_dir: Path
    st_dir: Path
    iec_dir: Path
    matiec: Matiec


def compile_st(setup: Setup, folder: Path, precision: str = "double", exports=None,
               matiec: Matiec | None = None, c_dir: Path | None = None, st_dir: Path | None = None) -> PlcBuild:
    """Generate C and ST into ``folder`` (every export of the arm unless ``exports`` is given) and
    compile the ST with iec2c. ``c_dir``, ``st_dir``: a generated C or ST folder of the arm to use
    instead of generating that one."""
    matiec = matiec or find_matiec()
    name, exports = setup.arm.name, tuple(exports or all_exports(setup))
    iec_dir = folder / "iec"
    if c_dir is None:
        c_dir = folder / "c"
        write(render(setup, exports, precision), c_dir)
    if st_dir is None:
        st_dir = folder / "st"
        write(render_st(setup, exports, precision), st_dir)
    iec_dir.mkdir(parents=True, exist_ok=True)
    run_checked([matiec.iec2c, "-I", matiec.lib, "-T", iec_dir, st_dir / f"{name}.st"], f"iec2c on {name}.st")
    return PlcBuild(setup, exports, precision, c_dir, st_dir, iec_dir, matiec)


def _blocks(exports) -> list[dict]:
    """Each PLC block as the driver sees it: matiec's upper-case struct and member names."""
    def port(name, numel, velocity=False):
        return {"member": st_name(name).upper(), "numel": numel, "velocity": int(velocity)}
    blocks = []
    for e in exports:
        if e.simulation_only:
            continue
        f = e.function
        blocks.append({"name": f.name(), "st_type": f.name().upper(),
                       "inputs": [port(f.name_in(i), f.numel_in(i), f.name_in(i) in VELOCITY_PORTS)
                                  for i in range(f.n_in())],
                       "outputs": [port(f.name_out(i), f.numel_out(i)) for i in range(f.n_out())]})
    return blocks


# gcc flags of the compare driver: its values do not depend on the -O level (x86-64 doubles and
# floats are SSE2 IEEE operations at every level, no -ffast-math, and gcc contracts to FMA only when
# optimising), and -O2 over matiec's C of a 4- or 6-joint arm takes minutes where -O0 takes seconds;
# unused sections dropped, as -O2 drops matiec's unused timer blocks (they need __CURRENT_TIME).
# Timing keeps -O2.
COMPARE_OPT, TIME_OPT = ("-O0", "-ffunction-sections", "-Wl,--gc-sections"), ("-O2",)


def _gcc(build: PlcBuild, sources: list[Path], exe: Path, extra: list[str] = (), opt=TIME_OPT) -> Path:
    # matiec's C needs GNU extensions and is not warning-free: compiled as it comes, without -Werror
    run_checked(["gcc", "-std=gnu99", *opt, "-D_POSIX_C_SOURCE=199309L", f"-I{build.matiec.lib / 'C'}",
                 f"-I{build.iec_dir}", f"-I{build.c_dir}", f"-I{BENCH_SOURCES}", *extra, "-o", exe, *sources,
                 build.c_dir / f"{build.setup.arm.name}.c", "-lm"], "building the PLC driver")
    return exe


REAL_TOL = 1e-5     # REAL blocks vs float C, relative to the output's scale (LREAL: bit for bit)


def driver(build: PlcBuild, folder: Path, tolerance: float | None = None, nonfinite: bool = False,
           opt=TIME_OPT) -> Path:
    """The compare/time driver of every block (see templates/plc_driver.in.c); ``tolerance``:
    0 for bit for bit (the LREAL default), REAL_TOL for float; ``nonfinite``: NaN, +-inf inputs too;
    ``opt``: gcc's optimisation flags."""
    if tolerance is None:
        tolerance = 0.0 if build.precision == "double" else REAL_TOL
    src = folder / "plc_driver.c"
    src.write_text(environment().get_template("plc_driver.in.c").render(
        name=build.setup.arm.name, blocks=_blocks(build.exports), tolerance=repr(float(tolerance)),
        specials=8 if nonfinite else 5))
    return _gcc(build, [src], folder / "plc_driver", opt=opt)


def compare_blocks(build: PlcBuild, folder: Path, trials: int = 1000, tolerance: float | None = None,
                   nonfinite: bool = False) -> dict:
    """Per block: trials, how many agreed (bit for bit in LREAL, REAL_TOL in REAL), worst relative."""
    exe = driver(build, folder, tolerance, nonfinite, COMPARE_OPT)
    out = run_checked([exe, "compare", trials], "comparing ST with C").stdout
    rows = [line.split() for line in out.splitlines()]
    return {name: {"agree": int(same), "trials": int(n), "worst_relative": float(worst)} for name, same, n, worst in rows}


def time_blocks(build: PlcBuild, folder: Path, repeats: int = 11) -> dict[str, dict]:
    """Per block: ns per call of the matiec-compiled block and of the C function (gcc -O2, host)."""
    out = run_checked([driver(build, folder), "time", repeats], "timing ST against C").stdout
    return {name: {"st_ns": float(st), "c_ns": float(c), "st_over_c": float(st) / float(c)}
            for name, st, c in (line.split() for line in out.splitlines())}


def controller_shim(build: PlcBuild, folder: Path) -> Path:
    """C source of st_controller_step: the compiled NAME_controller block behind controller_step's
    signature (see templates/plc_shim.in.c), for the harness's ST_SHIM option."""
    name = build.setup.arm.name
    if entries(build.setup.arm, build.setup.controller):
        raise UsageError(f"{name}: the PLC controller in the C harness's loop passes no runtime parameters yet: "
                         "run it with the arm's [parameters] runtime removed (the blocks themselves take p)")
    src = folder / "st_controller.c"
    src.write_text(environment().get_template("plc_shim.in.c").render(
        name=name, controller=f"{name}_controller".upper(), n=build.setup.arm.n))
    return src
