"""A mutation fuzzer of the four Python loaders: arm file, URDF + sidecar, trajectory, campaign spec.

Each input is a seed file (the built-in arm, the UR5 of example-robot-data with a sidecar, a small
URDF with every shape, the example trajectories and campaign spec) with one to three mutations:
a value replaced by an extreme one (huge, tiny, NaN, of another type, a long string, a path out of
the package), a line deleted, duplicated or moved, or bytes flipped, inserted or cut. The oracle:
every input either loads (into values that are all finite) or raises one of the CLI's expected
errors (ArmFileError, UsageError, TrajectoryError) with a short message; any other exception, a
numpy overflow warning, a hang (--timeout per input) or running out of memory (--memory-mb) is a
finding, kept by (target, exception, innermost frame) with its first input in --findings.

    python fuzz/loaders.py --target arm --seconds 600           # a long run; --target all: each in turn
    python fuzz/loaders.py --target urdf --runs 2000 --seed 7   # a fixed number of inputs
"""
from __future__ import annotations

import argparse
import dataclasses
import importlib.metadata
import json
import math
import random
import re
import resource
import shutil
import signal
import sys
import tempfile
import time
import traceback
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from codegen.description.load import load_setup  # noqa: E402
from codegen.description.schema import ArmFileError  # noqa: E402
from codegen.paths import DEFAULT_ARM, UsageError  # noqa: E402
from codegen.simulation.trajectory import TrajectoryError, load_trajectory  # noqa: E402

EXPECTED = (ArmFileError, UsageError, TrajectoryError)
MESSAGE_LINE_MAX = 2000      # characters of one line of an error message
MESSAGE_LINES_MAX = 200
EXAMPLES = ROOT / "examples"
UR5 = "ur_description/urdf/ur5_robot.urdf"

TOML_VALUES = ["0", "-0.0", "-1", "1", "1e308", "-1e308", "1e-300", "1e200", "1e-200", "1e6", "1.000001e6",
               "1e-9", "9e-10", "9223372036854775807", "-9223372036854775808", "1" + "0" * 400, "nan", "inf",
               "-inf", '"x"', '""', '"' + "a" * 5000 + '"', "[]", "[1e308, 1e308, 0]", "[[1, 2], [3]]", "{}",
               "true", "{ a = 1 }", "[0, 0]", "[1, 2, 3, 4]", '["pid"]', '[["pid"]]', "10000000000",
               '"../../etc/passwd"', '{ dist = "normal", mean = 0, std = 0 }',
               '{ dist = "uniform", low = 1, high = 0 }',
               '{ dist = "normal", mean = 1, std = 1 }', '{ dist = "choice", values = [] }', "1979-05-27",
               "[" * 3000 + "]" * 3000]
XML_VALUES = ["", "nan", "inf", "-1", "0", "1e308", "-1e308", "1e-300", "1 1", "1 2 3 4", "1e308 1e308 0", "abc",
              "x" * 5000, "../outside.stl", "package://x/../../outside.stl", "/etc/hostname", "file:///etc/hostname",
              "fixed", "floating", "planar", "continuous", "prismatic", "0 0 0", "m" * 300 + ".stl",
              "a/" * 3000 + "m.stl", "package://" + "p" * 300 + "/m.stl", "tri.stl", "package://in/tri.stl",
              "package://x/in/../../outside.stl"]
NUMBER = re.compile(r"-?\d+(\.\d+)?([eE][-+]?\d+)?")


class _Timeout(BaseException):
    """Raised by the timer inside a loader that takes too long (BaseException: not swallowed)."""


# -- seeds ---------------------------------------------------------------------------------

def _robot(path: str) -> Path | None:
    try:
        files = importlib.metadata.files("example-robot-data") or []
    except importlib.metadata.PackageNotFoundError:
        return None
    found = [f for f in files if str(f).endswith(path)]
    return Path(found[0].locate()) if found else None


SMALL_URDF = """<?xml version="1.0"?>
<robot name="small">
  <link name="base"/>
  <link name="l1"><inertial><mass value="2"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.01"/>
    </inertial><collision><origin xyz="0 0 0.1"/><geometry><cylinder radius="0.05" length="0.2"/></geometry></collision>
  </link>
  <link name="l2"><inertial><origin xyz="0.1 0 0"/><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <collision><geometry><box size="0.3 0.05 0.05"/></geometry></collision></link>
  <link name="l3"><inertial><mass value="0.5"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial><collision><geometry><mesh filename="tri.stl" scale="0.1 0.1 0.1"/></geometry></collision>
    <collision><geometry><sphere radius="0.03"/></geometry></collision></link>
  <link name="tool"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.2" rpy="1.5708 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  <joint name="j3" type="prismatic"><parent link="l2"/><child link="l3"/><origin xyz="0.3 0 0"/>
    <axis xyz="1 0 0"/><limit lower="0" upper="0.2" effort="10" velocity="1"/></joint>
  <joint name="fix" type="fixed"><parent link="l3"/><child link="tool"/><origin xyz="0.05 0 0"/></joint>
</robot>
"""
SMALL_SIDECAR = """name = "small"
slices = 10
tool = [0.01, 0.0, 0.0]
[fluid]
density = 1000.0
[drive]
i_p = 50.0
[link.l2]
radius = 0.03
length = 0.3
axis = [1.0, 0.0, 0.0]
[controller]
control_period = 0.001
tau_filter = 0.005
"""
UR5_SIDECAR = """[fluid]
medium = "water"
[link.shoulder_link]
radius = 0.06
length = 0.15
axis = [0.0, 0.0, 1.0]
[chain]
base = "base_link"
"""


def _binary_stl(triangles: list) -> bytes:
    import struct
    data = b"\0" * 80 + struct.pack("<I", len(triangles))
    for tri in triangles:
        data += struct.pack("<12fH", 0, 0, 1, *[c for v in tri for c in v], 0)
    return data


class Target:
    """A loader, its seed files, and where its mutated input is written."""

    def __init__(self, name: str, work: Path):
        self.name, self.work = name, work
        self.seeds: list[dict[str, str]] = []     # file name -> text; the first file is mutated most
        getattr(self, f"_setup_{name}")()

    # seeds and loaders, per target
    def _setup_arm(self):
        self.seeds = [{"arm.toml": DEFAULT_ARM.read_text()}]
        for extra in sorted((EXAMPLES / "arms").glob("*.toml")):
            self.seeds.append({"arm.toml": extra.read_text()})

    def _load_arm(self, files):
        return load_setup(files["arm.toml"])

    def _setup_urdf(self):
        (self.work / "tri.stl").write_bytes(_binary_stl([((0, 0, 0), (1, 0, 0), (0, 1, 0)),
                                                        ((0, 0, 0), (0, 1, 0), (0, 0, 1))]))
        (self.work.parent / "outside.stl").write_bytes(_binary_stl([((0, 0, 0), (1, 0, 0), (0, 1, 0))]))
        self.seeds = [{"robot.urdf": SMALL_URDF, "hydro.toml": SMALL_SIDECAR}]
        ur5 = _robot(UR5)
        if ur5 is not None:
            # a copy of the package with its collision meshes, so that package:// paths resolve
            package = self.work / "example-robot-data" / "robots" / "ur_description"
            shutil.copytree(ur5.parent.parent / "meshes" / "ur5" / "collision",
                            package / "meshes" / "ur5" / "collision", dirs_exist_ok=True)
            (package / "urdf").mkdir(parents=True, exist_ok=True)
            self.ur5_dir = package / "urdf"
            text = ur5.read_text()
            no_meshes = re.sub(r"<collision>.*?</collision>", "", text, flags=re.S)
            self.seeds += [{"robot.urdf": no_meshes, "hydro.toml": UR5_SIDECAR},
                           {"ur5/robot.urdf": text, "hydro.toml": UR5_SIDECAR}]

    def _load_urdf(self, files):
        urdf = files.get("robot.urdf") or files["ur5/robot.urdf"]
        return load_setup(urdf, files["hydro.toml"])

    def _setup_trajectory(self):
        from codegen.description.load import default_setup
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            setup = default_setup()
        # a control period of 10 ms keeps a valid table short (the loader's checks do not depend on it)
        self.setup = dataclasses.replace(setup, controller=dataclasses.replace(setup.controller, control_period=0.01,
                                                                               tau_filter=0.01))
        joint = 'kind = "joint"\nwaypoints = [[0.0, 0.0, -0.5, 0.5], [0.5, 0.2, -0.4, 0.6], [1.0, 0.1, -0.5, 0.4]]\n'
        cart = 'kind = "cartesian"\nwaypoints = [[0.0, -0.3, 0.5, 0.7], [0.5, -0.2, 0.5, 0.7], [1.0, -0.1, 0.5, 0.7]]\n'
        self.seeds = [{"t.toml": joint}, {"t.toml": cart}]
        for extra in sorted((EXAMPLES / "trajectories").glob("puma3*.toml")):
            self.seeds.append({"t.toml": extra.read_text()})

    def _load_trajectory(self, files):
        return load_trajectory(files["t.toml"], self.setup)

    def _setup_spec(self):
        from codegen.description.load import default_setup
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self.setup = default_setup()
        self.seeds = [{"spec.toml": p.read_text()} for p in sorted((EXAMPLES / "campaigns").glob("*.toml"))]
        self.seeds.append({"spec.toml": 'runs = 4\nmodes = ["pid"]\n[param]\npayload_mass = { dist = "normal", '
                                        'mean = 1.0, std = 0.5, low = 0.0, high = 3.0 }\n'})

    def _load_spec(self, files):
        from codegen.campaign.spec import draws, parameter, read_spec
        spec = read_spec(files["spec.toml"], self.setup)
        values = draws(spec)                 # an accepted spec's draws stay inside the harness's bounds
        for name in spec.params:
            p, v = parameter(name), values[name]
            if not (np.all(np.isfinite(v)) and v.min() >= p.lo and v.max() <= p.hi):
                raise AssertionError(f"param.{name}: draws reach [{v.min()}, {v.max()}] outside [{p.lo}, {p.hi}]")
        return spec

    # one input
    def write(self, texts: dict[str, str]) -> dict[str, Path]:
        paths = {}
        for name, text in texts.items():
            path = self.ur5_dir / Path(name).name if name.startswith("ur5/") else self.work / name
            path.write_bytes(text.encode("utf-8", "surrogatepass"))
            paths[name] = path
        return paths

    def load(self, paths: dict[str, Path]):
        return getattr(self, f"_load_{self.name}")(paths)


# -- mutations ------------------------------------------------------------------------------

def _mutate_value(text: str, rng: random.Random, xml: bool) -> str:
    if xml:
        spans = [m.span(1) for m in re.finditer(r'="([^"]*)"', text)]
        values = XML_VALUES + [m.group(1) for m in re.finditer(r'name="([^"]*)"', text)]   # swap names
    else:
        spans = [m.span(1) for m in re.finditer(r"=\s*([^\n#]+)", text)]
        values = TOML_VALUES
    if not spans:
        return text
    a, b = rng.choice(spans)
    old = text[a:b]
    if not xml and NUMBER.fullmatch(old.strip()) and rng.random() < 0.3:
        new = repr(float(old) * rng.choice([-1, 10, 1e3, 1e-3, 1e100, 1e-100]))    # scaled, still a float
    elif xml and rng.random() < 0.3 and NUMBER.match(old):
        new = " ".join(rng.choice(XML_VALUES[:8]) if rng.random() < 0.5 else w for w in old.split())
    else:
        new = rng.choice(values)
    return text[:a] + new + text[b:]


def _mutate_lines(text: str, rng: random.Random, xml: bool) -> str:
    lines = text.split("\n")
    if len(lines) < 2:
        return text
    i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
    op = rng.randrange(4)
    if op == 0:
        del lines[i]
    elif op == 1:
        lines.insert(i, lines[j])
    elif op == 2:
        lines[i], lines[j] = lines[j], lines[i]
    else:
        lines.insert(i, rng.choice(['unknown_key = 1', '[link.nowhere]', '[[link]]', 'name = "b"', '[param]',
                                    'trajectory = "nope.toml"']) if not xml else
                     rng.choice(['<joint name="jx" type="fixed"><parent link="l3"/><child link="l1"/></joint>',
                                 '<link name="l1"/>', '<joint name="j1" type="revolute"/>', "<inertial/>",
                                 '<collision><geometry><mesh/></geometry></collision>']))
    return "\n".join(lines)


def _mutate_bytes(text: str, rng: random.Random, xml: bool) -> str:
    if not text:
        return text
    i = rng.randrange(len(text))
    op = rng.randrange(4)
    if op == 0:
        char = chr(rng.choice([0, 9, 10, 34, 39, 60, 62, 91, 93, 61, 0xFFFD, rng.randrange(32, 127)]))
        return text[:i] + char + text[i + 1:]
    if op == 1:
        return text[:i] + text[i: i + rng.randrange(1, 64)] * rng.randrange(2, 4) + text[i:]
    if op == 2:
        return text[:i] + text[i + rng.randrange(1, 32):]
    return text[:i]


MUTATORS = (_mutate_value, _mutate_value, _mutate_value, _mutate_lines, _mutate_bytes)


def mutate(seed: dict[str, str], rng: random.Random) -> dict[str, str]:
    files = dict(seed)
    names = list(files)
    for _ in range(rng.choice((1, 1, 2, 3))):
        name = names[0] if rng.random() < 0.7 or len(names) == 1 else rng.choice(names[1:])
        files[name] = rng.choice(MUTATORS)(files[name], rng, name.endswith(".urdf"))
    return files


# -- the oracle -----------------------------------------------------------------------------

def _all_finite(value, depth: int = 0) -> bool:
    """Every float in a loaded value is finite (voltage_limit's inf means no limit)."""
    if depth > 6:
        return True
    if isinstance(value, float):
        return math.isfinite(value) or value == math.inf
    if isinstance(value, np.ndarray):
        return value.dtype.kind not in "fc" or bool(np.all(np.isfinite(value)))
    if isinstance(value, (tuple, list)):
        return all(_all_finite(v, depth + 1) for v in value)
    if isinstance(value, dict):
        return all(_all_finite(v, depth + 1) for v in value.values())
    if dataclasses.is_dataclass(value):
        return all(_all_finite(getattr(value, f.name), depth + 1) for f in dataclasses.fields(value))
    return True


def _where(exc: BaseException) -> str:
    """The innermost frame of the exception in the project (else the innermost of all)."""
    frames = traceback.extract_tb(exc.__traceback__)
    ours = [f for f in frames if "/codegen/" in f.filename] or frames
    if not ours:
        return "?"
    f = ours[-1]
    return f"{Path(f.filename).name}:{f.lineno}"


def build(setup) -> None:
    """What ``generate`` computes before writing: every export, and the finite check."""
    from codegen.export.catalog import all_exports
    from codegen.export.finite import check_finite
    check_finite(setup, all_exports(setup))


def judge(load, paths, deep: bool = False) -> tuple[str, str | None]:
    """('loaded' | 'refused', None) or ('finding', key). ``deep``: a loaded arm is also built."""
    try:
        result = load(paths)
        if deep and _all_finite(result):
            build(result)
    except EXPECTED as exc:
        lines = str(exc).splitlines()
        if not lines or len(lines) > MESSAGE_LINES_MAX or max(len(line) for line in lines) > MESSAGE_LINE_MAX:
            return "finding", f"{type(exc).__name__} with a message of {len(lines)} lines, " \
                              f"{max(map(len, lines), default=0)} characters at most"
        return "refused", None
    except _Timeout:
        return "finding", "hang (timeout)"
    except MemoryError as exc:
        return "finding", f"MemoryError at {_where(exc)}"
    except Exception as exc:                                        # noqa: BLE001 - the finding itself
        return "finding", f"{type(exc).__name__} at {_where(exc)}: {str(exc)[:120]}"
    if not _all_finite(result):
        return "finding", "loaded with a non-finite value"
    return "loaded", None


# -- the campaign ---------------------------------------------------------------------------

def fuzz(target: str, runs: int | None = None, seconds: float | None = None, seed: int = 0,
         timeout: float = 10.0, findings_dir: Path | None = None, build_every: int = 50,
         progress: float = 0.0) -> dict:
    """Fuzz one target for ``runs`` inputs or ``seconds``; returns counts and findings. Every
    ``build_every``-th arm or URDF input is also built and checked as ``generate`` does (0: never);
    every ``progress`` seconds (0: never) the counts so far go to stderr."""
    rng = random.Random(seed)
    counts = {"loaded": 0, "refused": 0, "finding": 0}
    findings: dict[str, int] = {}
    with tempfile.TemporaryDirectory(prefix=f"fuzz_{target}_") as tmp:
        work = Path(tmp) / "x" / "in"
        work.mkdir(parents=True)
        t = Target(target, work)
        start, n = time.perf_counter(), 0
        last = start
        old = signal.signal(signal.SIGALRM, _alarm)
        try:
            while (runs is None or n < runs) and (seconds is None or time.perf_counter() - start < seconds):
                texts = mutate(rng.choice(t.seeds), rng)
                paths = t.write(texts)
                signal.setitimer(signal.ITIMER_REAL, timeout)
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    warnings.filterwarnings("error", category=RuntimeWarning, module="numpy")
                    deep = target in ("arm", "urdf") and build_every > 0 and n % build_every == 0
                    verdict, key = judge(t.load, paths, deep)
                signal.setitimer(signal.ITIMER_REAL, 0)
                counts[verdict] += 1
                n += 1
                if progress and time.perf_counter() - last >= progress:
                    last = time.perf_counter()
                    print(json.dumps({"target": target, "inputs": n, "seconds": round(last - start), **counts,
                                      "findings": len(findings)}), file=sys.stderr, flush=True)
                if key is not None:
                    key = f"{target}: {key}"
                    if key not in findings and findings_dir is not None:
                        _keep(findings_dir, len(findings), key, texts)
                    findings[key] = findings.get(key, 0) + 1
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, old)
        elapsed = time.perf_counter() - start
    return {"target": target, "inputs": n, "seconds": round(elapsed, 1), "per_second": round(n / elapsed, 1),
            **counts, "findings": findings}


def _alarm(signum, frame):
    raise _Timeout


def _keep(folder: Path, index: int, key: str, texts: dict[str, str]) -> None:
    case = Path(folder) / f"{index:03d}"
    case.mkdir(parents=True, exist_ok=True)
    (case / "finding.txt").write_text(key + "\n")
    for name, text in texts.items():
        (case / Path(name).name).write_bytes(text.encode("utf-8", "surrogatepass"))


def _limit_memory(megabytes: int) -> None:
    """Address space: what the process has now plus ``megabytes`` (a MemoryError is a finding)."""
    with open("/proc/self/status") as f:
        size_kb = next(int(line.split()[1]) for line in f if line.startswith("VmSize:"))
    limit = size_kb * 1024 + megabytes * 2 ** 20
    resource.setrlimit(resource.RLIMIT_AS, (limit, resource.getrlimit(resource.RLIMIT_AS)[1]))


TARGETS = ("arm", "urdf", "trajectory", "spec")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--target", choices=TARGETS + ("all",), default="all")
    p.add_argument("--seconds", type=float, help="per target (default: 60 unless --runs)")
    p.add_argument("--runs", type=int, help="inputs per target")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--timeout", type=float, default=10.0, help="s per input before it counts as a hang")
    p.add_argument("--build-every", type=int, default=50,
                   help="build and finite-check every Nth arm/URDF input as generate does (0: never)")
    p.add_argument("--memory-mb", type=int, default=2048, help="memory an input may add before it is a finding")
    p.add_argument("--findings", type=Path, default=Path(tempfile.gettempdir()) / "uwcodegen_fuzz_findings",
                   help="folder for the first input of each finding")
    args = p.parse_args(argv)
    seconds = args.seconds if args.seconds is not None or args.runs is not None else 60.0
    _limit_memory(args.memory_mb)
    total = 0
    for target in (TARGETS if args.target == "all" else (args.target,)):
        result = fuzz(target, args.runs, seconds, args.seed, args.timeout, args.findings / target, args.build_every,
                      progress=60.0)
        print(json.dumps(result), flush=True)
        total += len(result["findings"])
    return 1 if total else 0


if __name__ == "__main__":
    sys.exit(main())
