"""Is a generated folder what generation writes now? Compare it file by file with a fresh one.

The files compared are those generation writes (the fresh folder's, its manifest among them) and
those the folder's own manifest says an earlier generation wrote there; any other file in the
folder is the user's and is left alone (as ``render.write`` leaves it).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .render import owned

EXCERPT = 100           # characters of a differing line shown


@dataclass(frozen=True)
class Difference:
    """One file of the folder that is not what generation writes."""
    file: str
    kind: str                  # "differs", "missing" (generation writes it), "left over" (no longer written)
    line: int = 0              # "differs": the first differing line, 1-based
    expected: str = ""         # that line as generation writes it ("" past the end of the file)
    found: str = ""            # that line in the folder

    def where(self) -> str:
        """The file and line, in a few words."""
        return {"missing": f"{self.file} is missing", "left over": f"{self.file} is no longer generated"}.get(
            self.kind, f"{self.file} line {self.line} differs")

    def describe(self) -> str:
        """where() and, for a differing line, the line in the folder and as generation writes it."""
        if self.kind != "differs":
            return self.where()
        return f"{self.where()}: {_excerpt(self.found)}; generation writes {_excerpt(self.expected)}"


def _excerpt(line: str) -> str:
    if not line:
        return "end of file"
    line = line.rstrip("\n")
    return repr(line if len(line) <= EXCERPT else line[:EXCERPT] + "...")


def first_differing_line(expected: bytes, found: bytes) -> tuple[int, str, str] | None:
    """(line number, expected line, found line) of the first line where two texts differ."""
    if expected == found:
        return None
    a = expected.decode(errors="replace").splitlines(keepends=True)
    b = found.decode(errors="replace").splitlines(keepends=True)
    for k in range(max(len(a), len(b))):
        x, y = (a[k] if k < len(a) else ""), (b[k] if k < len(b) else "")
        if x != y:
            return k + 1, x, y
    return len(a), a[-1] if a else "", b[-1] if b else ""      # the same lines, other bytes (encoding)


def compare_folders(fresh: Path, folder: Path) -> list[Difference]:
    """The files of ``folder`` that differ from ``fresh`` (a folder generation just wrote), in name order."""
    fresh, folder = Path(fresh), Path(folder)
    written = sorted(p.name for p in fresh.iterdir() if p.is_file())
    found = []
    for name in written:
        if not (folder / name).is_file():
            found.append(Difference(name, "missing"))
            continue
        where = first_differing_line((fresh / name).read_bytes(), (folder / name).read_bytes())
        if where:
            found.append(Difference(name, "differs", *where))
    found += [Difference(name, "left over") for name in sorted(owned(folder) - set(written))
              if (folder / name).is_file()]
    return found
