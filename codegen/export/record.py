"""The generation record: what a generated folder was made from and with, written as one line into
its header (``NAME.h``, or ``NAME.st`` for the Structured Text target) so that ``python -m codegen
check`` can regenerate it the same way and say what changed when the files differ.

The line is ``uwcodegen-record: {json}`` with the keys of ``FIELDS``; it sits in the header's first
comment, so it is text a C or IEC 61131-3 compiler never reads.
"""
from __future__ import annotations

import json
from pathlib import Path

import casadi as ca

from ..version import __version__

MARK = "uwcodegen-record:"
# key -> what it is (the order of the line); "arm" is the arm file's name (a URDF's, for a URDF arm),
# "sha256" that of its bytes (a URDF's followed by its sidecar's)
FIELDS = {"arm": "arm file (or URDF) name", "sha256": "sha256 of the arm file's bytes (URDF + sidecar)",
          "target": "generate --target", "precision": "generate --precision",
          "uwcodegen": "the generator's version", "casadi": "CasADi's version"}
OPTIONS = ("target", "precision")                 # the generate options the record keeps
TOOLS = ("uwcodegen", "casadi")
HEADER_SUFFIXES = {".h": "c", ".st": "st"}        # the file holding the record, per target


def record(setup, target: str, precision: str) -> dict:
    """The record of the files ``generate --target target --precision precision`` writes for ``setup``."""
    return {"arm": Path(setup.arm.source).name, "sha256": setup.arm.sha256, "target": target,
            "precision": precision, "uwcodegen": __version__, "casadi": ca.__version__}


def record_line(setup, target: str, precision: str) -> str:
    """The record as the header's comment line shows it (no comment delimiter can occur in it)."""
    text = json.dumps(record(setup, target, precision), separators=(", ", ": "))
    return f"{MARK} {text}".replace("*/", "* /").replace("*)", "* )")


def read_record(folder: Path) -> tuple[Path, dict] | None:
    """(header file, record) of a generated folder, or None when no header in it carries one. A
    record with a key missing or another key is None too (it is not one this version wrote)."""
    for path in sorted(Path(folder).iterdir()):
        if path.suffix not in HEADER_SUFFIXES or not path.is_file():
            continue
        for line in path.read_text(errors="replace").splitlines()[:40]:
            _, mark, rest = line.partition(MARK)
            if not mark:
                continue
            try:
                found = json.loads(rest)
            except json.JSONDecodeError:
                return None
            return (path, found) if isinstance(found, dict) and set(found) == set(FIELDS) else None
    return None
