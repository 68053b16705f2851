"""What the generated code costs on a Cortex-M4F, and what static analysis says of it.

Per generated function and precision: flash (.text + .rodata) and RAM (.data + .bss) bytes of the
function compiled alone for the M4F, worst-case stack from -fstack-usage (entry point plus the
kernel it calls; libm excluded), work-array bytes, op counts by kind, undefined symbols. The
emulated firmware run (instruction count of one controller_step, agreement with the host), and
cppcheck's MISRA C:2012 addon and gcc -fanalyzer on controller_step, before (CasADi's raw output)
and after the generator's rewrites.
"""
from __future__ import annotations

import re
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from ..description.settings import Setup
from ..export.c_source import casadi_reference
from ..export.catalog import all_exports
from ..export.opcount import op_counts
from ..export.render import render, write
from ..tools import MATH_C_FLAGS, SINGLE_C_FLAGS, STRICT_C_FLAGS, require, run
from .firmware import build_firmware, run_qemu
from .vectors import write_vectors_header

M4F = ["-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16"]   # with -O2 and MATH_C_FLAGS
PRECISIONS = ("double", "float")
ANALYZED = "controller_step"          # the function a firmware engineer flashes


def _sections(obj: Path) -> dict[str, int]:
    """Bytes per kind (text, rodata, data, bss) and per named section (e.g. text.NAME_fn_eval)."""
    out = run(["arm-none-eabi-size", "-A", obj]).stdout
    sizes = Counter()
    for name, size in re.findall(r"^(\.\S+)\s+(\d+)", out, re.M):
        for kind in ("text", "rodata", "data", "bss"):
            if name == f".{kind}" or name.startswith(f".{kind}."):
                sizes[kind] += int(size)
                if name != f".{kind}":
                    sizes[name[1:]] += int(size)
    return dict(sizes)


def _stack(su: Path, name: str) -> int:
    """Worst stack of a call: the flat entry's frame (plus the frame of the function it calls per
    stage, if any), or the CasADi-convention entry's frame plus the flat entry (libm excluded)."""
    frames = {m[0]: int(m[1]) for m in re.findall(r":([\w.]+)\s+(\d+)\s+\w+", su.read_text())}
    # the static function a plant step calls once per stage (export.c_emitter.helper_name)
    called = max((v for k, v in frames.items() if re.search(r"_(body|x\d+)$", k)), default=0)
    flat = frames.get(f"{name}_eval", 0) + called
    return max(flat, frames.get(name, 0) + flat)


def _compile_m4f(source: Path, precision: str, obj: Path, math_flags: bool = True):
    """arm-none-eabi-gcc -O2 with the strict flags, one section per function, -fstack-usage (OBJ.su
    beside the object); returns the finished process (RuntimeError when it fails)."""
    flags = STRICT_C_FLAGS + (SINGLE_C_FLAGS if precision == "float" else ())
    proc = run(["arm-none-eabi-gcc", *M4F, *flags, "-O2", "-ffunction-sections", "-fdata-sections", "-fstack-usage",
                "-c", Path(source).resolve(), *(MATH_C_FLAGS if math_flags else ()), "-o", Path(obj).resolve()],
               cwd=Path(obj).parent)
    if proc.returncode != 0:
        raise RuntimeError(f"{Path(source).name} ({precision}) does not compile for the M4F:\n{proc.stderr}")
    return proc


def function_costs(setup: Setup, precision: str, tmp: Path) -> dict[str, dict]:
    """Each exported function generated and compiled on its own for the M4F."""
    costs = {}
    name = setup.arm.name
    for e in all_exports(setup):
        f = e.function
        folder = tmp / precision / f.name()
        files = render(setup, [e], precision)
        write(files, folder)
        obj = folder / "f.o"
        source = folder / (f"{name}_sim.c" if e.simulation_only else f"{name}.c")    # render puts the plant apart
        _compile_m4f(source, precision, obj)
        sec = _sections(obj)
        _compile_m4f(source, precision, folder / "errno.o", math_flags=False)       # the same without MATH_C_FLAGS
        with_errno = _sections(folder / "errno.o")
        undefined = sorted(set(re.findall(r"U (\S+)", run(["arm-none-eabi-nm", "-u", obj]).stdout)))
        costs[f.name()] = {
            "flash_bytes": sec.get("text", 0) + sec.get("rodata", 0),
            "flash_bytes_eval": sec.get(f"text.{f.name()}_eval", 0),
            "flash_bytes_with_math_errno": with_errno.get("text", 0) + with_errno.get("rodata", 0),
            "ram_bytes": sec.get("data", 0) + sec.get("bss", 0),
            "stack_bytes": _stack(folder / "f.su", f.name()),
            "ops": op_counts(f),
            "undefined_symbols": undefined,
        }
    return costs


def firmware_file_costs(folder: Path, name: str, precision: str, functions, tmp: Path) -> dict:
    """The firmware file NAME.c of a generated folder compiled for the M4F as above: flash (.text +
    .rodata) and RAM (.data + .bss) of the whole file (every function firmware may link), the stack
    of each of ``functions`` (names) and the worst of them."""
    require("arm-none-eabi-gcc", "arm-none-eabi-size")
    tmp.mkdir(parents=True, exist_ok=True)
    obj = tmp / "firmware.o"
    _compile_m4f(Path(folder) / f"{name}.c", precision, obj)
    sec = _sections(obj)
    stacks = {f: _stack(tmp / "firmware.su", f) for f in functions}
    return {"flash_bytes": sec.get("text", 0) + sec.get("rodata", 0), "ram_bytes": sec.get("data", 0) + sec.get("bss", 0),
            "stack_bytes": max(stacks.values(), default=0), "stack_bytes_by_function": stacks}


def firmware_run(setup: Setup, precision: str, vectors, tmp: Path) -> dict:
    model = tmp / f"model_{precision}"
    write(render(setup, all_exports(setup), precision), model)
    vdir = tmp / f"vectors_{precision}"
    vdir.mkdir(parents=True, exist_ok=True)
    write_vectors_header(vdir / "vectors.h", vectors, precision)
    elf = build_firmware(model, setup.arm.name, vdir, tmp / f"fw_{precision}")
    r = run_qemu(elf)
    return {"exit_code": r.exit_code, "vectors": r.vectors, "skipped_sign_ambiguous": r.skipped,
            "failures": r.failures, "worst_relative_difference": r.worst_relative,
            "controller_step_instructions": round(r.instructions_per_step, 1)}


def _misra(src_dir: Path) -> dict[str, int]:
    proc = run(["cppcheck", "--addon=misra", "--std=c99", "--quiet", "--template={id}",
                 *sorted(src_dir.glob("*.c"))])
    return dict(sorted(Counter(l.strip() for l in proc.stderr.splitlines() if l.startswith("misra")).items()))


def _analyzer(src_dir: Path) -> int:
    proc = run(["gcc", "-std=c99", "-fanalyzer", "-O1", "-c", *sorted(src_dir.glob("*.c")), "-o", "/dev/null"]
                if len(list(src_dir.glob("*.c"))) == 1 else
                ["gcc", "-std=c99", "-fanalyzer", "-O1", "-fsyntax-only", *sorted(src_dir.glob("*.c"))])
    return len(re.findall(r"warning: .*\[-Wanalyzer", proc.stderr))


# MISRA C:2012 rules the generated C deviates from, and why (the deviation table of docs/embedded.md)
DEVIATIONS = {
    "misra-c2012-2.3": "the header's NAME_real typedef is for the caller's declarations, unused inside the library",
    "misra-c2012-2.5": "the header's macros (port sizes, period, modes, version) are for the caller, "
                       "unused inside the library",
    "misra-c2012-8.9": "NAME_zeros (what a null input reads) is shared by every function's CasADi-convention entry of "
                       "its file; in a file of one function (one function generated alone) it has one user",
    "misra-c2012-8.7": "every function is the library's external interface, called from the user's translation units",
}


def _reference_folder(setup: Setup, exports, folder: Path) -> Path:
    """CasADi's own C for the same functions (single precision), as CasADi writes it."""
    folder.mkdir(parents=True, exist_ok=True)
    for name, text in casadi_reference([e.function for e in exports], f"{setup.arm.name}_casadi", "float").items():
        (folder / name).write_text(text)
    return folder


def static_analysis(setup: Setup, tmp: Path) -> dict:
    """MISRA C:2012 (cppcheck addon) and gcc -fanalyzer findings: CasADi's own C for controller_step
    (before), the emitted controller_step, and the firmware file NAME.c (every function firmware links)
    in both precisions. NAME_sim.c (the simulation plant, never on a target) is left out: it is three
    quarters of cppcheck's time and no firmware compiles it."""
    require("cppcheck")
    exports = all_exports(setup)
    step = [e for e in exports if e.function.name().endswith(ANALYZED)]
    before = _reference_folder(setup, step, tmp / "sa_before")
    folders = {"after": (tmp / "sa_after", step, "float"), "all_double": (tmp / "sa_all_double", exports, "double"),
               "all_float": (tmp / "sa_all_float", exports, "float")}
    for folder, chosen, precision in folders.values():
        write(render(setup, chosen, precision), folder)
        (folder / "CMakeLists.txt").unlink()
        (folder / f"{setup.arm.name}_sim.c").unlink(missing_ok=True)
    result = {"function": f"{setup.arm.name}_{ANALYZED}", "precision": "float",
              "gcc_analyzer_before": _analyzer(before)}
    with ThreadPoolExecutor(max_workers=2) as pool:     # cppcheck's addon takes ~2 min per full model
        misra = {key: pool.submit(_misra, folder) for key, (folder, _, _) in [("before", (before, 0, 0)),
                                                                               *folders.items()]}
        for key, job in misra.items():
            result[f"misra_{key}"] = job.result()
    for key, (folder, _, _) in folders.items():
        result[f"gcc_analyzer_{key}"] = _analyzer(folder)
    result["deviations"] = DEVIATIONS
    return result
