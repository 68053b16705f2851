"""Reading a TOML table field by field, with one clear error per bad field.

Every accessor names the file and the dotted field path in its error, says what was
expected and what was found, and `Table.done()` refuses keys nobody asked for (a typo
in a field name must not silently fall back to a default).
"""
from __future__ import annotations

import math

import numpy as np

from .model import freeze

REQUIRED = object()


class ArmFileError(ValueError):
    """A bad arm description: the message names the file, the field and the fix."""


def _kind(value) -> str:
    return type(value).__name__


class Table:
    """A view of one TOML table that remembers which keys were read."""

    def __init__(self, data: dict, path: str, source: str):
        self.data, self.path, self.source = data, path, source
        self.used: set[str] = set()

    def field(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def fail(self, key: str, expected: str, got=None) -> ArmFileError:
        got_txt = "" if got is None else f", got {got!r} ({_kind(got)})"
        return ArmFileError(f"{self.source}: field '{self.field(key)}': expected {expected}{got_txt}")

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default=REQUIRED):
        self.used.add(key)
        if key not in self.data:
            if default is REQUIRED:
                raise ArmFileError(f"{self.source}: missing field '{self.field(key)}': add it to the file")
            return default
        return self.data[key]

    def number(self, key, default=REQUIRED, *, lo=None, lo_open=False, hi=None, unit=""):
        value = self.raw(key, default)
        bounds = _bounds_text(lo, lo_open, hi, unit)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, f"a number{bounds}", value)
        value = float(value)
        if not math.isfinite(value):
            raise self.fail(key, f"a finite number{bounds}", value)
        if lo is not None and (value < lo or (lo_open and value == lo)):
            raise self.fail(key, f"a number{bounds}", value)
        if hi is not None and value > hi:
            raise self.fail(key, f"a number{bounds}", value)
        return value

    def integer(self, key, default=REQUIRED, *, lo=None):
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(key, "an integer" + (f" >= {lo}" if lo is not None else ""), value)
        if lo is not None and value < lo:
            raise self.fail(key, f"an integer >= {lo}", value)
        return value

    def string(self, key, default=REQUIRED, *, choices=None):
        value = self.raw(key, default)
        if not isinstance(value, str):
            raise self.fail(key, "a string", value)
        if choices is not None and value not in choices:
            raise self.fail(key, "one of " + ", ".join(repr(c) for c in choices), value)
        return value

    def vector(self, key, default=REQUIRED, size=3):
        value = self.raw(key, default)
        if not (isinstance(value, (list, tuple)) and len(value) == size
                and all(_is_num(x) for x in value)):
            raise self.fail(key, f"a list of {size} numbers", value)
        return tuple(float(x) for x in value)

    def matrix3(self, key, default=REQUIRED, *, scalar_ok=False):
        """A 3x3 matrix given as 3x3 nested list, as a 3-list (diagonal) or a number."""
        value = self.raw(key, default)
        if scalar_ok and _is_num(value):
            return freeze(float(value) * np.eye(3))
        if isinstance(value, (list, tuple)) and len(value) == 3 and all(_is_num(x) for x in value):
            return freeze(np.diag([float(x) for x in value]))
        if (isinstance(value, (list, tuple)) and len(value) == 3
                and all(isinstance(r, (list, tuple)) and len(r) == 3 and all(_is_num(x) for x in r)
                        for r in value)):
            return freeze(np.array(value, dtype=float))
        what = "a number, " if scalar_ok else ""
        raise self.fail(key, what + "a list of 3 numbers (diagonal) or a 3x3 nested list", value)

    def table(self, key, default=REQUIRED) -> "Table":
        value = self.raw(key, default)
        if not isinstance(value, dict):
            raise self.fail(key, "a table", value)
        return Table(value, self.field(key), self.source)

    def tables(self, key) -> list["Table"]:
        value = self.raw(key)
        if not (isinstance(value, list) and value and all(isinstance(t, dict) for t in value)):
            raise self.fail(key, "an array of tables ([[" + self.field(key) + "]]) with at least one entry",
                            value if not isinstance(value, list) else None)
        return [Table(t, f"{self.field(key)}[{i}]", self.source) for i, t in enumerate(value)]

    def done(self):
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            where = f"table '{self.path}'" if self.path else "the top level"
            raise ArmFileError(f"{self.source}: unknown field '{self.field(unknown[0])}' in {where}: "
                               f"remove it or fix its spelling (known: {', '.join(sorted(self.used))})")


def _is_num(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)



def _bounds_text(lo, lo_open, hi, unit) -> str:
    parts = []
    if lo is not None:
        parts.append(f"{'>' if lo_open else '>='} {lo:g}")
    if hi is not None:
        parts.append(f"<= {hi:g}")
    text = (" " + " and ".join(parts)) if parts else ""
    return text + (f" [{unit}]" if unit else "")
