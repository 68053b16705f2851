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
from pathlib import Path

from ..description.settings import Setup
from ..export.c_source import work_sizes
from ..export.catalog import all_exports
from ..export.opcount import op_counts
from ..export.render import render, write
from ..tools import SINGLE_C_FLAGS, STRICT_C_FLAGS, require, run
from .firmware import build_firmware, run_qemu
from .vectors import write_vectors_header

M4F = ["-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16"]
PRECISIONS = ("double", "float")
POINTER_BYTES, INT_BYTES = 4, 8       # M4: 32-bit pointers; casadi_int is long long
ANALYZED = "controller_step"          # the function a firmware engineer flashes


def _sections(obj: Path) -> dict[str, int]:
    out = run(["arm-none-eabi-size", "-A", obj]).stdout
    sizes = Counter()
    for name, size in re.findall(r"^(\.\S+)\s+(\d+)", out, re.M):
        for kind in ("text", "rodata", "data", "bss"):
            if name == f".{kind}" or name.startswith(f".{kind}."):
                sizes[kind] += int(size)
    return dict(sizes)


def _stack(su: Path, entry: str) -> int:
    """Entry point's frame plus the largest frame of a static function it may call."""
    frames = {m[0]: int(m[1]) for m in re.findall(r":([\w.]+)\s+(\d+)\s+\w+", su.read_text())}
    callees = [v for k, v in frames.items() if "casadi_f" in k]
    return frames.get(entry, 0) + (max(callees) if callees else 0)


def function_costs(setup: Setup, precision: str, tmp: Path) -> dict[str, dict]:
    """Each exported function generated and compiled on its own for the M4F."""
    costs = {}
    real_bytes = 8 if precision == "double" else 4
    name = setup.arm.name
    for e in all_exports(setup):
        f = e.function
        folder = tmp / precision / f.name()
        files = render(setup, [e], precision)
        write(files, folder)
        sizes = work_sizes(files[f"{name}_casadi.c"], f.name())
        obj = folder / "f.o"
        flags = STRICT_C_FLAGS + (SINGLE_C_FLAGS if precision == "float" else ())
        proc = run(["arm-none-eabi-gcc", *M4F, *flags, "-O2", "-ffunction-sections", "-fdata-sections",
                    "-fstack-usage", "-c", f"{name}_casadi.c", "-o", obj], cwd=folder)
        if proc.returncode != 0:
            raise RuntimeError(f"{f.name()} ({precision}) does not compile for the M4F:\n{proc.stderr}")
        sec = _sections(obj)
        undefined = sorted(set(re.findall(r"U (\S+)", run(["arm-none-eabi-nm", "-u", obj]).stdout)))
        costs[f.name()] = {
            "flash_bytes": sec.get("text", 0) + sec.get("rodata", 0),
            "ram_bytes": sec.get("data", 0) + sec.get("bss", 0),
            "stack_bytes": _stack(folder / "f.su", f.name()),
            "work_bytes": (sizes["sz_arg"] + sizes["sz_res"]) * POINTER_BYTES + sizes["sz_iw"] * INT_BYTES
            + sizes["sz_w"] * real_bytes,
            "ops": op_counts(f),
            "undefined_symbols": undefined,
        }
    return costs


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


def static_analysis(setup: Setup, tmp: Path) -> dict:
    require("cppcheck")
    export = [e for e in all_exports(setup) if e.function.name().endswith(ANALYZED)]
    after, before = tmp / "sa_after", tmp / "sa_before"
    write(render(setup, export, "float"), after)
    write(render(setup, export, "float", raw=True), before)
    for d in (after, before):
        for name in ("CMakeLists.txt",):
            (d / name).unlink()
    return {"function": f"{setup.arm.name}_{ANALYZED}", "precision": "float",
            "misra_before": _misra(before), "misra_after": _misra(after),
            "gcc_analyzer_before": _analyzer(before), "gcc_analyzer_after": _analyzer(after)}
