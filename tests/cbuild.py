"""Compile generated C under the strict flag set, for loading back into the tests."""
import subprocess
from pathlib import Path

from codegen.tools import STRICT_C_FLAGS


def compile_shared(src_dir: Path, out: Path, extra=()) -> Path:
    sources = sorted(str(p) for p in Path(src_dir).glob("*.c"))
    cmd = ["gcc", *STRICT_C_FLAGS, *extra, "-O2", "-fPIC", "-shared", "-o", str(out), *sources, "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0 and not proc.stderr.strip(), f"{' '.join(cmd)}\n{proc.stderr}"
    return out
