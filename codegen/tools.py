"""External tools: one way to run them, one set of strict C flags, one check that they exist."""
from __future__ import annotations

import shutil
import subprocess

from .paths import ToolMissing

# the flags every generated C file must compile under without a warning
STRICT_C_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror")
# added for single precision: no silent float <-> double promotion
SINGLE_C_FLAGS = ("-Wdouble-promotion", "-Wfloat-conversion", "-Wconversion")
# recommended for the generated code: libm's errno is never needed (square roots are taken of
# fmax(., 0) only), and without this flag GCC keeps a libm call path at every sqrt (values are the
# same either way; on the Cortex-M4F it is a fifth of controller_step's code)
MATH_C_FLAGS = ("-fno-math-errno",)

DEBIAN_PACKAGE = {"arm-none-eabi-gcc": "gcc-arm-none-eabi libnewlib-arm-none-eabi",
                  "arm-none-eabi-size": "binutils-arm-none-eabi", "arm-none-eabi-nm": "binutils-arm-none-eabi",
                  "qemu-system-arm": "qemu-system-arm", "cppcheck": "cppcheck", "cmake": "cmake",
                  "gcc": "gcc", "clang": "clang", "valgrind": "valgrind"}


def require(*tools: str) -> None:
    """Raise ToolMissing naming every missing tool and the Debian package that brings it."""
    missing = [t for t in tools if shutil.which(t) is None]
    if missing:
        packages = " ".join(dict.fromkeys(DEBIAN_PACKAGE.get(t, t) for t in missing))
        raise ToolMissing(f"not installed: {', '.join(missing)} (Debian: apt-get install {packages})")


def run(cmd, cwd=None) -> subprocess.CompletedProcess:
    """Run a command, capturing its text output; never raises on a non-zero exit."""
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, cwd=cwd)


def run_checked(cmd, what: str, cwd=None) -> subprocess.CompletedProcess:
    """Run a command; a non-zero exit raises RuntimeError saying what failed, with its output."""
    proc = run(cmd, cwd)
    if proc.returncode != 0:
        raise RuntimeError(f"{what} failed (exit {proc.returncode}: {' '.join(str(c) for c in cmd)}):\n"
                           f"{proc.stdout}\n{proc.stderr}".rstrip())
    return proc
