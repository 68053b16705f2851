"""The Cortex-M4F firmware test: build ``firmware/m4f`` with arm-none-eabi-gcc and run it on
the emulated mps2-an386 board (QEMU, semihosting, exit status passed through)."""
from __future__ import annotations

import re
import subprocess
from dataclasses import dataclass
from pathlib import Path

from ..paths import FIRMWARE
from ..tools import require, run_checked


def build_firmware(model_dir: Path, name: str, vectors_dir: Path, build_dir: Path) -> Path:
    require("arm-none-eabi-gcc", "cmake")
    run_checked(["cmake", "-S", FIRMWARE, "-B", build_dir,
                 f"-DCMAKE_TOOLCHAIN_FILE={FIRMWARE / 'toolchain-cortex-m4f.cmake'}",
                 f"-DMODEL_DIR={Path(model_dir).resolve()}", f"-DMODEL_NAME={name}",
                 f"-DVECTORS_DIR={Path(vectors_dir).resolve()}", "-DCMAKE_BUILD_TYPE=Release"], "configuring the firmware")
    run_checked(["cmake", "--build", build_dir], "building the firmware")
    return Path(build_dir) / "controller_test.elf"


@dataclass(frozen=True)
class QemuResult:
    exit_code: int
    vectors: int
    skipped: int
    failures: int
    worst_relative: float
    instructions_per_step: float
    output: str


QEMU_TIMEOUT = 120   # s


def run_qemu(elf: Path) -> QemuResult:
    require("qemu-system-arm")
    cmd = ["qemu-system-arm", "-machine", "mps2-an386", "-cpu", "cortex-m4", "-nographic", "-monitor", "none",
           "-serial", "none", "-semihosting-config", "enable=on,target=native", "-icount", "shift=0",
           "-kernel", str(elf)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=QEMU_TIMEOUT)
    text = proc.stdout + proc.stderr          # QEMU writes semihosting output to stderr
    fields = dict(re.findall(r"(\w+) (\d+)", text))
    if "vectors" not in fields:
        raise RuntimeError(f"firmware printed no result (exit {proc.returncode}): {text}")
    per_tick = int(fields["calibration_insns"]) / int(fields["calibration_ticks"])
    active = int(fields["vectors"])
    return QemuResult(proc.returncode, int(fields["vectors"]), int(fields["skipped"]), int(fields["failures"]),
                      int(fields["worst_relative_e9"]) * 1e-9, int(fields["ticks_all"]) * per_tick / active,
                      text.strip())
