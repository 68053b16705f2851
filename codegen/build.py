"""The build of the C harness: which generated functions each program needs, one translation unit
per function compiled side by side, and every object cached by content.

A command asks for programs (``build``: ``uwharness``, ``libuwh.so``, ``uwhang``); this module
knows the harness sources and the generated functions each program links (``PROGRAMS``), compiles
each function of ``export.render.render_units`` as a file of its own (a program links only what it
calls: ``run`` compiles no batched plant, no regressor), on every core at once, the largest first,
with the optimisation level ``OPT_LEVEL`` chosen by measured runtime cost. An object is cached under
the SHA-256 of what makes it (compiler, flags, its source and the headers it reads) in
``cache_dir()``, so ``run``, ``faults``, ``campaign`` and ``tune`` compile a function of the same
source once (``run`` and ``faults`` on the same arm share everything; ``campaign`` and ``tune`` their
plant, whose coefficients are runtime); the programs are linked into the command's folder each time (a fraction of a second).
The flags are CMake's for c_harness/ (``-O3 -DNDEBUG`` and the harness's warnings as errors; the
generated files with the header's recommended flags): the results are those of the CMake build.
"""
from __future__ import annotations

import hashlib
import os
import subprocess
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from .paths import C_HARNESS
from .tools import MATH_C_FLAGS, STRICT_C_FLAGS, require, run_checked

CACHE_ENV = "UWCODEGEN_CACHE"      # the cache folder (default: $XDG_CACHE_HOME/uwcodegen, ~/.cache/uwcodegen)
CC = "gcc"
# the loop's functions (c_harness/loop.c, through model_config.h) and hang mode's (c_harness/hang.c)
LOOP_FUNCTIONS = ("measure", "controller_step", "controller_law", "reference_load", "gripper", "plant_step",
                  "plant_step_unloaded")
HANG_FUNCTIONS = ("vehicle_motion", "hang_load", "static_reaction", "station_keeper", "allocation", "hang_step",
                  "hang_log")


@dataclass(frozen=True)
class Program:
    sources: tuple[str, ...]        # of c_harness/
    functions: tuple[str, ...]      # generated functions it links (NAME_<fn>)
    shared: bool = False


PROGRAMS = {
    "uwharness": Program(("harness.c", "loop.c", "scenario.c", "faults.c", "table.c"), LOOP_FUNCTIONS),
    "libuwh.so": Program(("library.c", "loop.c", "scenario.c", "faults.c"), LOOP_FUNCTIONS, shared=True),
    "uwhang": Program(("hang.c", "loop.c", "scenario.c", "faults.c", "table.c"), LOOP_FUNCTIONS + HANG_FUNCTIONS),
}
RELEASE = ("-O3", "-DNDEBUG")      # CMake's Release, as c_harness/CMakeLists.txt builds
HARNESS_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-Wshadow", "-Wconversion",
                 "-D_POSIX_C_SOURCE=199309L", "-fPIC")
GENERATED_FLAGS = (*STRICT_C_FLAGS, *MATH_C_FLAGS, "-fPIC")
# optimisation level per generated function, where it is not Release's -O3: the plant's steps
# (straight-line code of thousands of statements calling one ODE function) at -O1 compile in a third
# of -O3's time and ran at the same speed within the noise (bench/build_levels.py, docs/performance.md)
OPT_LEVEL = {"plant_step": "-O1", "plant_step_unloaded": "-O1", "plant_step_batch": "-O1"}


def cache_dir() -> Path:
    """Where objects are kept: $UWCODEGEN_CACHE, else $XDG_CACHE_HOME/uwcodegen (~/.cache/uwcodegen)."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "uwcodegen"


@lru_cache(maxsize=1)
def compiler_id() -> str:
    """What the compiler says it is (part of every object's key)."""
    return subprocess.run([CC, "--version"], capture_output=True, text=True).stdout.splitlines()[0]


@dataclass
class Report:
    """What a build did: per object, seconds compiling (None: taken from the cache) and its flags."""
    compiled: dict = field(default_factory=dict)     # file -> (seconds or None, opt level)
    link_s: float = 0.0
    wall_s: float = 0.0

    def line(self) -> str:
        fresh = [s for s, _ in self.compiled.values() if s is not None]
        return (f"{len(fresh)} of {len(self.compiled)} files compiled ({sum(fresh):.1f} s of compiler time), "
                f"the rest from the cache; {self.wall_s:.1f} s")


def _key(*parts) -> str:
    h = hashlib.sha256()
    for p in parts:
        h.update(p.encode() if isinstance(p, str) else p)
        h.update(b"\0")
    return h.hexdigest()


@dataclass(frozen=True)
class Job:
    """One object to make: ``label`` (the file), the command's parts and its cache key."""
    label: str
    source: Path
    flags: tuple[str, ...]
    includes: tuple[Path, ...]
    key: str

    def command(self, out) -> list:
        return [CC, *self.flags, *(f"-I{p}" for p in self.includes), "-c", self.source, "-o", out]


def _compile(job: Job, objects: Path) -> tuple:
    """The object of ``job`` from the cache, or compiled into it; (path, seconds or None)."""
    obj = objects / job.key[:2] / f"{job.key}.o"
    if obj.is_file():
        return obj, None
    obj.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=obj.parent, suffix=".o.tmp")
    os.close(fd)
    start = time.perf_counter()
    try:
        run_checked(job.command(tmp), f"compiling {job.source.name}")
        os.replace(tmp, obj)           # atomic: a concurrent build of the same key sees a whole object
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return obj, time.perf_counter() - start


def sources(name: str, units: dict[str, str], folder: Path) -> Path:
    """Writes the units and model_config.h into ``folder/src`` (what the objects are compiled from,
    to read or debug; a file already equal is left alone); returns that folder."""
    src = Path(folder) / "src"
    src.mkdir(parents=True, exist_ok=True)
    for fname, text in {**units, "model_config.h": _config(name)}.items():
        path = src / fname
        if not path.is_file() or path.read_text() != text:
            path.write_text(text)
    return src


def _config(name: str) -> str:
    text = (C_HARNESS / "model_config.h.in").read_text()
    return text.replace("@MODEL_NAME@", name).replace("@MODEL_UPPER@", name.upper())


def plan(name: str, units: dict[str, str], src: Path, programs, levels: dict | None = None,
         harness_flags: tuple[str, ...] = ()) -> list[Job]:
    """The objects ``programs`` need, largest first (they bound the wall time); ``levels``:
    function -> optimisation flag instead of ``OPT_LEVEL``'s, ``harness_flags``: added to the harness's
    own files (a benchmark's, e.g. -DLOOP_PROFILE)."""
    levels = {**OPT_LEVEL, **(levels or {})}
    header, config = units[f"{name}.h"], _config(name)
    harness_headers = "".join(p.read_text() for p in sorted(C_HARNESS.glob("*.h")))
    jobs = []
    for fn in sorted({fn for p in programs for fn in PROGRAMS[p].functions}):
        fname = f"{name}_{fn}.c"
        if fname not in units:
            raise ValueError(f"{name}: the harness needs {name}_{fn}, which this model does not export")
        flags = (*GENERATED_FLAGS, levels.get(fn, RELEASE[0]), RELEASE[1])
        jobs.append(Job(fname, src / fname, flags, (src,), _key(compiler_id(), *flags, header, units[fname])))
    for c in sorted({s for p in programs for s in PROGRAMS[p].sources}):
        flags = (*HARNESS_FLAGS, *RELEASE, *harness_flags)
        jobs.append(Job(c, C_HARNESS / c, flags, (src, C_HARNESS),
                        _key(compiler_id(), *flags, header, config, harness_headers, (C_HARNESS / c).read_text())))
    return sorted(jobs, key=lambda j: -len(units.get(j.label, "")))


def build(name: str, units: dict[str, str], folder: Path, programs=("uwharness", "libuwh.so"),
          jobs: int | None = None, levels: dict | None = None,
          harness_flags: tuple[str, ...] = ()) -> tuple[dict[str, Path], Report]:
    """Link ``programs`` of the model ``name`` (``units``: ``render_units``' files) into ``folder``;
    returns program -> path and what was compiled (``levels``, ``harness_flags``: as ``plan``'s)."""
    require(CC)
    folder = Path(folder)
    todo = plan(name, units, sources(name, units, folder), programs, levels, harness_flags)
    objects = cache_dir() / "objects"
    try:
        objects.mkdir(parents=True, exist_ok=True)
    except OSError:                    # no cache where it should be (read-only home): this build's own
        objects = folder / "objects"
    report, start = Report(), time.perf_counter()
    with ThreadPoolExecutor(max_workers=jobs or os.cpu_count() or 1) as pool:
        done = {j.label: (j, pool.submit(_compile, j, objects)) for j in todo}
        obj = {}
        for label, (j, future) in done.items():
            obj[label], seconds = future.result()
            report.compiled[label] = (seconds, next(f for f in j.flags if f.startswith("-O")))
    link_start, out = time.perf_counter(), {}
    for p in programs:
        prog = PROGRAMS[p]
        files = [obj[c] for c in prog.sources] + [obj[f"{name}_{fn}.c"] for fn in prog.functions]
        target, tmp = folder / p, folder / f".{p}.tmp"
        run_checked([CC, *(["-shared"] if prog.shared else []), "-o", tmp, *files, "-lm"], f"linking {p}")
        os.replace(tmp, target)
        out[p] = target
    report.link_s = time.perf_counter() - link_start
    report.wall_s = time.perf_counter() - start
    return out, report

