"""``python -m codegen report``: what the generated code costs on a Cortex-M4F.

Per generated function and precision: flash (.text + .rodata) and RAM (.data + .bss) bytes of the
function compiled alone for the M4F, worst-case stack from -fstack-usage (entry point plus the
kernel it calls; libm excluded), work-array bytes, op counts by kind, undefined symbols. Then the
emulated firmware test (instruction count of one controller_step, agreement with the host), and
static analysis (cppcheck's MISRA C:2012 addon and gcc -fanalyzer) of the firmware artefact,
controller_step, before (CasADi's raw output) and after the generator's rewrites.
"""
from __future__ import annotations

import json
import re
import subprocess
import tempfile
import time
from collections import Counter
from pathlib import Path

from .arm import Arm
from .catalog import all_exports
from .embedded import build_firmware, record_vectors, require, run_qemu, write_vectors_header
from .export import render, work_sizes, write
from .opcount import op_counts
from .trajectory import reference

M4F = ["-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16"]
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror"]
SINGLE = ["-Wdouble-promotion", "-Wfloat-conversion", "-Wconversion"]
PRECISIONS = ("double", "float")
POINTER_BYTES, INT_BYTES = 4, 8       # M4: 32-bit pointers; casadi_int is long long
ANALYZED = "controller_step"          # the function a firmware engineer flashes


def _run(cmd, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, cwd=cwd)


def _sections(obj: Path) -> dict[str, int]:
    out = _run(["arm-none-eabi-size", "-A", obj]).stdout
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


def function_costs(arm: Arm, precision: str, tmp: Path) -> dict[str, dict]:
    """Each exported function generated and compiled on its own for the M4F."""
    costs = {}
    real_bytes = 8 if precision == "double" else 4
    for e in all_exports(arm):
        f = e.function
        folder = tmp / precision / f.name()
        files = render(arm, [e], precision)
        write(files, folder)
        sizes = work_sizes(files[f"{arm.name}_casadi.c"], f.name())
        obj = folder / "f.o"
        flags = STRICT + (SINGLE if precision == "float" else [])
        proc = _run(["arm-none-eabi-gcc", *M4F, *flags, "-O2", "-ffunction-sections", "-fdata-sections",
                     "-fstack-usage", "-c", f"{arm.name}_casadi.c", "-o", obj], cwd=folder)
        if proc.returncode != 0:
            raise RuntimeError(f"{f.name()} ({precision}) does not compile for the M4F:\n{proc.stderr}")
        sec = _sections(obj)
        undefined = sorted(set(re.findall(r"U (\S+)", _run(["arm-none-eabi-nm", "-u", obj]).stdout)))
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


def firmware_run(arm: Arm, precision: str, vectors, tmp: Path) -> dict:
    model = tmp / f"model_{precision}"
    write(render(arm, all_exports(arm), precision), model)
    vdir = tmp / f"vectors_{precision}"
    vdir.mkdir(parents=True, exist_ok=True)
    write_vectors_header(vdir / "vectors.h", vectors, precision)
    elf = build_firmware(model, arm.name, vdir, tmp / f"fw_{precision}")
    r = run_qemu(elf)
    return {"exit_code": r.exit_code, "vectors": r.vectors, "skipped_sign_ambiguous": r.skipped,
            "failures": r.failures, "worst_relative_difference": r.worst_relative,
            "controller_step_instructions": round(r.instructions_per_step, 1)}


def _misra(src_dir: Path) -> dict[str, int]:
    proc = _run(["cppcheck", "--addon=misra", "--std=c99", "--quiet", "--template={id}",
                 *sorted(src_dir.glob("*.c"))])
    return dict(sorted(Counter(l.strip() for l in proc.stderr.splitlines() if l.startswith("misra")).items()))


def _analyzer(src_dir: Path) -> int:
    proc = _run(["gcc", "-std=c99", "-fanalyzer", "-O1", "-c", *sorted(src_dir.glob("*.c")), "-o", "/dev/null"]
                if len(list(src_dir.glob("*.c"))) == 1 else
                ["gcc", "-std=c99", "-fanalyzer", "-O1", "-fsyntax-only", *sorted(src_dir.glob("*.c"))])
    return len(re.findall(r"warning: .*\[-Wanalyzer", proc.stderr))


def static_analysis(arm: Arm, tmp: Path) -> dict:
    require("cppcheck")
    export = [e for e in all_exports(arm) if e.function.name().endswith(ANALYZED)]
    after, before = tmp / "sa_after", tmp / "sa_before"
    write(render(arm, export, "float"), after)
    write(render(arm, export, "float", raw=True), before)
    for d in (after, before):
        for name in ("CMakeLists.txt",):
            (d / name).unlink()
    return {"function": f"{arm.name}_{ANALYZED}", "precision": "float",
            "misra_before": _misra(before), "misra_after": _misra(after),
            "gcc_analyzer_before": _analyzer(before), "gcc_analyzer_after": _analyzer(after)}


def embedded_report(arm: Arm, out: Path, vectors_count: int = 1000, analysis: bool = True) -> dict:
    require("arm-none-eabi-gcc", "arm-none-eabi-size", "arm-none-eabi-nm", "qemu-system-arm")
    start = time.monotonic()
    report = {"arm": arm.name, "target": "Cortex-M4F (" + " ".join(M4F) + "), gcc -O2",
              "functions": {}, "firmware": {}}
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        for precision in PRECISIONS:
            report["functions"][precision] = function_costs(arm, precision, tmp)
        vectors = record_vectors(arm, reference(arm), vectors_count)
        for precision in PRECISIONS:
            report["firmware"][precision] = firmware_run(arm, precision, vectors, tmp)
        if analysis:
            report["static_analysis"] = static_analysis(arm, tmp)
    report["seconds"] = round(time.monotonic() - start, 1)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=2) + "\n")
    return report


def print_report(report: dict) -> None:
    print(f"{'function':28s} {'prec':6s} {'flash B':>8s} {'RAM B':>6s} {'stack B':>8s} {'ops':>6s}  undefined")
    for precision, funcs in report["functions"].items():
        for name, c in funcs.items():
            print(f"{name:28s} {precision:6s} {c['flash_bytes']:8d} {c['ram_bytes']:6d} {c['stack_bytes']:8d} "
                  f"{c['ops']['total']:6d}  {' '.join(c['undefined_symbols'])}")
    for precision, r in report["firmware"].items():
        print(f"M4F emulated controller_step ({precision}): {r['controller_step_instructions']} instructions, "
              f"{r['vectors']} vectors, {r['failures']} failures, worst relative {r['worst_relative_difference']:.2e}")
    if "static_analysis" in report:
        sa = report["static_analysis"]
        print(f"MISRA C:2012 findings ({sa['function']}): before {sum(sa['misra_before'].values())}, "
              f"after {sum(sa['misra_after'].values())}; gcc -fanalyzer: {sa['gcc_analyzer_after']}")
