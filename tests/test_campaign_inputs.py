"""Issue 20, campaign spec and engine: every bad input through the CLI is one `error:` line, exit
status 2, no traceback and nothing written to --out; a corrupt part on resume is set aside and its
runs redone; Ctrl-C stops with one line and a resume command that completes the campaign."""
import json
import os
import shlex
import shutil
import signal
import subprocess
import sys
import time

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import codegen
from codegen.campaign.engine import CORRUPT, MANIFEST, PARTS, TABLE, run_campaign
from codegen.campaign.spec import MAX_DRAWS, read_spec
from tools import require_tools

pytestmark = pytest.mark.filterwarnings("ignore:.*triangle inequality")

DRAWS = 40
# 0.35 s of the paper's path, one mode, one run per part: about 20 runs/s on one worker
SPEC = f"""
seed = 5
runs = {DRAWS}
modes = ["pid"]
batch = 1
[scenario]
duration = 0.35
[param]
payload_mass = {{ dist = "uniform", low = 0.0, high = 2.0 }}
noise_x2 = {{ dist = "normal", mean = 0.05, std = 0.02, low = 0.0 }}
"""
INTERRUPTED = 130          # the CLI's exit status after a Ctrl-C
STARTUP_TIMEOUT_S = 120    # generate + build + cluster start before the first part
EXIT_TIMEOUT_S = 30        # from SIGINT to exit


def cli(*args, cwd, timeout=300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "codegen", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=timeout)


def assert_refused(proc, fragment: str, out) -> None:
    """Exit 2, one `error:` message holding ``fragment``, no traceback, nothing at ``out``."""
    err = proc.stderr
    assert proc.returncode == 2, f"exit {proc.returncode}, expected 2; stderr: {err[-2000:]}"
    assert "Traceback" not in err, f"a traceback on stderr:\n{err[-3000:]}"
    assert err.startswith("error: ") and err.count("error: ") == 1, f"not one error message:\n{err}"
    assert fragment in err, f"{fragment!r} not in the message:\n{err}"
    assert not os.path.exists(out), f"{out} was written: {sorted(os.listdir(out))}"


def snapshot(folder) -> dict:
    """Every file under ``folder`` -> (size, mtime_ns): what a refused command must leave as it was."""
    return {str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns)
            for p in sorted(folder.rglob("*")) if p.is_file()}


def assert_every_run_once(table, reference, where: str) -> None:
    """The runs 0 .. n-1 each once, every column but wall_s equal to the reference campaign's."""
    runs = table.column("run").to_pylist()
    assert runs == list(range(reference.num_rows)), f"{where}: runs {runs} are not 0..{reference.num_rows - 1} once"
    for name in reference.column_names:
        if name == "wall_s":
            continue
        a, b = table.column(name).to_pylist(), reference.column(name).to_pylist()
        bad = [k for k, (x, y) in enumerate(zip(a, b)) if not (x == y or x != x and y != y)]
        assert not bad, f"{where}: column {name} differs first at run {bad[0]}: {a[bad[0]]!r} vs {b[bad[0]]!r}"


def copy_campaign(done, out) -> None:
    """OUT of a campaign copied without its CMake build folder (a CMake cache is tied to its path)."""
    shutil.copytree(done, out, ignore=shutil.ignore_patterns("build_*"))


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("spec") / "tiny.toml"
    path.write_text(SPEC)
    return path


@pytest.fixture(scope="module")
def complete(tmp_path_factory, spec_file):
    """A finished campaign of SPEC on one worker: its folder and its table."""
    require_tools("cmake", "gcc")
    setup = codegen.default_setup()
    out = tmp_path_factory.mktemp("complete") / "out"
    return out, pq.read_table(run_campaign(setup, read_spec(spec_file, setup), out, workers=1))


BAD_JOINT_TRAJECTORY = 'kind = "joint"\nwaypoints = [[0.0, 0.0, 0.0, 0.0]]\n'   # one waypoint: two or more needed
SPEC_CASES = [
    ("modes = [[\"pid\"]]\n", [], "field 'modes'"),
    ("[param]\nnoise_x2 = { dist = \"normal\", mean = 0.1, std = 0.0, low = 0.0, high = 1.0 }\n", [],
     "field 'param.noise_x2.std': expected a number > 0"),
    ("runs = 10000000000\n", [], f"field 'runs': expected an integer in [1, {MAX_DRAWS}]"),
    ("", ["--runs", MAX_DRAWS + 1], f"--runs {MAX_DRAWS + 1}: at most {MAX_DRAWS} draws"),
    ("[param]\npayload_time = nan\n", [], "field 'param.payload_time': expected a finite number"),
    ("[param]\npayload_time = inf\n", [], "field 'param.payload_time': expected a finite number"),
    ("[param]\njitter = { dist = \"uniform\", low = -inf, high = 0.5 }\n", [], "field 'param.jitter.low'"),
    ("[param]\nnoise_x2 = { dist = \"normal\", mean = 0.0, std = 1.0 }\n", ["--runs", 1], "draws reach"),
    ("[param]\nnoise_x2 = { dist = \"normal\", mean = 0.0, std = 1.0 }\n", [], "draws reach"),
    ("[param]\njitter = { dist = \"normal\", mean = 0.5, std = 1.0, low = 0.0 }\n", [],
     "whatever the number of runs"),
    ("[scenario]\ntrajectory = \"nowhere.toml\"\n", [], "field 'scenario.trajectory'"),
    ("[scenario]\ntrajectory = \"bad_trajectory.toml\"\n", [], "bad_trajectory.toml: field 'waypoints'"),
]


@pytest.mark.parametrize("extra,args,fragment", SPEC_CASES,
                         ids=["modes_nested", "std_zero", "runs_huge", "runs_option_huge", "fixed_nan", "fixed_inf",
                              "uniform_minus_inf", "normal_no_clip_1_run", "normal_no_clip", "normal_one_clip",
                              "trajectory_missing", "trajectory_invalid"])
def test_bad_spec_is_one_message_before_anything_is_written(tmp_path, extra, args, fragment):
    (tmp_path / "bad_trajectory.toml").write_text(BAD_JOINT_TRAJECTORY)
    spec = tmp_path / "bad.toml"
    spec.write_text("seed = 1\n" + ("" if extra.startswith("runs =") else "runs = 4\n") + extra)
    out = tmp_path / "out"
    assert_refused(cli("campaign", "--spec", spec, "--out", out, "--workers", 1, *args, cwd=tmp_path), fragment, out)


@pytest.mark.parametrize("address,fragment", [
    ("tcp://127.0.0.1:notaport", "not a Dask scheduler address"),
    ("nonsense", "not a Dask scheduler address"),
    ("tcp://127.0.0.1:70000", "not a Dask scheduler address"),
    ("tcp://127.0.0.1:1", "nothing answers there"),       # nothing listens on port 1 (tcpmux) here
])
def test_bad_scheduler_is_one_message_and_writes_nothing(spec_file, tmp_path, address, fragment):
    out = tmp_path / "out"
    assert_refused(cli("campaign", "--spec", spec_file, "--out", out, "--scheduler", address, cwd=tmp_path),
                   fragment, out)


def test_corrupt_parts_are_set_aside_and_their_runs_redone(complete, spec_file, tmp_path):
    done, reference = complete
    out = tmp_path / "out"
    copy_campaign(done, out)
    (out / TABLE).unlink()
    parts = sorted((out / PARTS).glob("part-*.parquet"))
    truncated, empty = parts[3], parts[7]
    truncated.write_bytes(truncated.read_bytes()[:100])
    empty.write_bytes(b"")
    foreign = out / PARTS / "part-00000099.parquet"      # a Parquet file, but not of this campaign's columns
    pq.write_table(pa.table({"run": [5]}), foreign)
    proc = cli("campaign", "--spec", spec_file, "--out", out, "--workers", 1, cwd=tmp_path)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr[-3000:]
    for part in (truncated, empty, foreign):
        assert f"warning: {part}: unusable part" in proc.stderr, f"{part.name} not named:\n{proc.stderr}"
        assert (out / PARTS / CORRUPT / part.name).is_file(), f"{part.name} not moved to {PARTS}/{CORRUPT}"
    assert f"{DRAWS - 2} already in" in proc.stdout and "2 to run" in proc.stdout, proc.stdout[-2000:]
    assert_every_run_once(pq.read_table(out / TABLE), reference, "resumed over corrupt parts")


@pytest.mark.parametrize("content", ['{"digest": "ab', "", "[1, 2]"], ids=["truncated", "empty", "not_a_table"])
def test_unreadable_manifest_is_refused_with_the_command_to_start_over(complete, spec_file, tmp_path, content):
    done, _ = complete
    out = tmp_path / "out"
    copy_campaign(done, out)
    (out / MANIFEST).write_text(content)
    before = snapshot(out)
    proc = cli("campaign", "--spec", spec_file, "--out", out, "--workers", 1, cwd=tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr[-3000:]
    assert proc.stderr.startswith(f"error: {out / MANIFEST}: not a campaign manifest"), proc.stderr
    assert f"rm -r {out}" in proc.stderr, proc.stderr
    assert snapshot(out) == before, "the refused resume changed files in --out"


def test_ctrl_c_is_one_line_and_the_resume_command_completes_the_campaign(complete, spec_file, tmp_path):
    """SIGINT to the CLI's process group, as a terminal's Ctrl-C (the Dask workers get it too)."""
    _, reference = complete
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "codegen", "campaign", "--spec", str(spec_file), "--out", str(out),
                             "--workers", "1"], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    try:
        deadline = time.monotonic() + STARTUP_TIMEOUT_S
        while not any((out / PARTS).glob("part-*.parquet")) and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.01)
        assert proc.poll() is None, f"the campaign ended before the interrupt: {proc.stderr.read()[-2000:]}"
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=EXIT_TIMEOUT_S)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    kept = sum(pq.read_metadata(p).num_rows for p in (out / PARTS).glob("part-*.parquet"))
    assert proc.returncode == INTERRUPTED, f"exit {proc.returncode}, expected {INTERRUPTED}; stderr:\n{err[-3000:]}"
    assert "Traceback" not in err and err.count("\n") == 1, f"not one line on stderr:\n{err[-3000:]}"
    head = f"interrupted: {kept} runs kept in {out / PARTS}; resume with: "
    assert err.startswith(head), f"expected {head!r}..., got {err!r}"
    assert 0 < kept < DRAWS, f"{kept} of {DRAWS} runs kept: the interrupt was not mid-campaign"
    command = shlex.split(err[len(head):])
    assert command[:3] == ["python", "-m", "codegen"], command
    resumed = subprocess.run([sys.executable, *command[1:]], capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert f"{kept} already in" in resumed.stdout, resumed.stdout[-2000:]
    assert_every_run_once(pq.read_table(out / TABLE), reference, "resumed after Ctrl-C")
    assert json.loads((out / MANIFEST).read_text())["runs"] == DRAWS
