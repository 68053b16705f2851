"""Campaigns: identical tables whatever runs them (1 worker, 2 workers, a separate scheduler and
worker), a killed worker, resume, replay of a row with uwharness, spec errors, the sampling."""
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace

import numpy as np
import pyarrow.parquet as pq
import pytest

import codegen
from codegen.campaign.engine import PARTS, TABLE, plan, run_campaign
from codegen.campaign.spec import PARAMETERS, quantiles, read_spec
from codegen.description.schema import ArmFileError
from codegen.paths import UsageError
from tools import REPO, require_tools

pytestmark = pytest.mark.filterwarnings("ignore:.*triangle inequality")

DRAWS = 32
MODES = 2
# 1.5 s of the paper's path (about 30 ms a run): the friction step x1000 makes some runs diverge
SPEC = f"""
seed = 11
runs = {DRAWS}
modes = ["pid", "extended_observer"]
batch = 2
failure_mm = 20.0
[scenario]
duration = 1.5
[param]
friction_step_time = 0.8
friction_step_scale = {{ dist = "choice", values = [1.0, 1.5, 1000.0] }}
payload_mass = {{ dist = "uniform", low = 0.0, high = 3.0 }}
payload_time = 1.0
noise_x2 = {{ dist = "log-uniform", low = 0.01, high = 1.0 }}
noise_current = {{ dist = "normal", mean = 0.05, std = 0.05, low = 0.0 }}
encoder_counts = {{ dist = "choice", values = [4096, 65536, 0] }}
jitter = {{ dist = "uniform", low = 0.0, high = 0.5 }}
voltage_limit = {{ dist = "uniform", low = 0.2, high = 1.0 }}
[plot]
map = ["payload_mass", "voltage_limit"]
"""
STARTUP_TIMEOUT_S = 60


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("spec") / "small.toml"
    path.write_text(SPEC)
    return path


@pytest.fixture(scope="module")
def setup():
    return codegen.default_setup()


@pytest.fixture(scope="module")
def reference_table(tmp_path_factory, setup, spec_file):
    """The campaign on a LocalCluster of one worker."""
    require_tools("cmake", "gcc")
    out = tmp_path_factory.mktemp("one_worker")
    return pq.read_table(run_campaign(setup, read_spec(spec_file, setup), out, workers=1))


def assert_same_table(got, want, where):
    assert got.num_rows == want.num_rows == DRAWS * MODES, f"{where}: {got.num_rows} rows, expected {want.num_rows}"
    assert got.column("run").to_pylist() == list(range(DRAWS * MODES)), f"{where}: runs not each exactly once"
    for name in want.column_names:
        if name == "wall_s":
            continue
        a, b = np.array(got.column(name).to_pylist()), np.array(want.column(name).to_pylist())
        same = np.array_equal(a, b, equal_nan=True) if a.dtype.kind == "f" else np.array_equal(a, b)
        if not same:
            k = int(np.nonzero(~((a == b) | (a != a) & (b != b)))[0][0])
            raise AssertionError(f"{where}: column {name} differs first at run {k}: {a[k]!r} vs {b[k]!r}")


def test_reference_table_has_every_run_and_records_divergence(reference_table):
    t = reference_table
    finite = np.array(t.column("finite").to_pylist())
    assert t.num_rows == DRAWS * MODES
    assert 0 < (~finite).sum() < t.num_rows, f"{(~finite).sum()} of {t.num_rows} runs not finite: expected some"
    diverged = np.array(t.column("diverged_at_s").to_pylist())[~finite]
    assert np.all(diverged >= 0.8), f"non-finite runs diverged at {diverged.min()} s, before the x1000 step at 0.8 s"
    saturated = np.array(t.column("saturated_s").to_pylist())
    assert saturated.max() > 0, "no run reached the voltage limit: the saturation column is not exercised"


def test_p_star_table_in_the_library_gives_the_same_table(reference_table, setup, spec_file, tmp_path):
    """load_from = "table" through libuwh: each run makes its P* table in the caller's work buffer
    before the loop and calls controller_law; the table equals the online controller's to the bit."""
    table_setup = replace(setup, controller=replace(setup.controller, load_from="table"))
    got = pq.read_table(run_campaign(table_setup, read_spec(spec_file, table_setup), tmp_path / "table", workers=1))
    assert_same_table(got, reference_table, "load_from = table")


def test_two_workers_from_the_command_line_give_the_same_table(reference_table, spec_file, tmp_path):
    out = tmp_path / "two"
    proc = subprocess.run([sys.executable, "-m", "codegen", "campaign", "--spec", str(spec_file), "--workers", "2",
                           "--out", str(out)], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert_same_table(pq.read_table(out / TABLE), reference_table, "2 workers")
    for name in ("summary.json", "summary.md", "cdf.png", "sensitivity.png", "map.png"):
        assert (out / name).stat().st_size > 0, f"{name} not written"
    assert "--replay" in (out / "summary.md").read_text()
    import json
    summary = json.loads((out / "summary.json").read_text())
    diverged = int((~np.array(reference_table.column("finite").to_pylist())).sum())
    assert sum(m["non_finite"] for m in summary["modes"].values()) == summary["non_finite"] == diverged
    worst = summary["worst"][:min(diverged, 10)]
    assert all(not w["finite"] for w in worst), f"diverged runs are not ranked worst: {worst}"
    assert any(m["max_mm_quantiles"]["p100"] == float("inf") for m in summary["modes"].values())


def test_separate_scheduler_and_worker_processes_give_the_same_table(reference_table, setup, spec_file, tmp_path):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO)] + [p for p in [os.environ.get("PYTHONPATH")] if p])}
    sched_file = tmp_path / "scheduler.json"
    procs = []
    try:
        procs.append(subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", "0",
                                       "--no-dashboard", "--scheduler-file", str(sched_file)], env=env, cwd=tmp_path,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        deadline = time.monotonic() + STARTUP_TIMEOUT_S
        while not sched_file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        assert sched_file.exists(), "the dask scheduler did not start"
        procs.append(subprocess.Popen([sys.executable, "-m", "dask", "worker", "--scheduler-file", str(sched_file),
                                       "--nworkers", "2", "--nthreads", "1", "--no-dashboard"], env=env, cwd=tmp_path,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        import json
        from distributed import Client
        address = json.loads(sched_file.read_text())["address"]
        with Client(address, timeout="20s") as client:
            client.wait_for_workers(2, timeout=STARTUP_TIMEOUT_S)
        assert address.startswith("tcp://127.0.0.1:")
        table = run_campaign(setup, read_spec(spec_file, setup), tmp_path / "out", scheduler=address)
        assert_same_table(pq.read_table(table), reference_table, f"scheduler at {address}")
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def kill_on_its_second_batch(marker: str):
    """A Dask worker plugin: the first worker to start executing its second batch kills itself
    (SIGKILL), once per marker file. Mid-campaign by construction (one batch done, this one not),
    whatever the machine's speed: no count of parts that depends on timing. (A class made here is
    pickled by value: the workers need not import this file.)"""
    from distributed.diagnostics.plugin import WorkerPlugin

    class Kill(WorkerPlugin):
        name = "kill-on-its-second-batch"

        def __init__(self):
            self.started = 0

        def transition(self, key, start, finish, **kwargs):
            if finish != "executing":
                return
            self.started += 1
            if self.started != 2:
                return
            try:
                fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)      # one kill in all
            except FileExistsError:
                return
            os.write(fd, str(os.getpid()).encode())
            os.close(fd)
            os.kill(os.getpid(), signal.SIGKILL)
    return Kill()


def test_a_killed_worker_is_replaced_and_every_run_done_once(reference_table, setup, spec_file, tmp_path):
    from distributed import Client, LocalCluster
    marker = tmp_path / "killed_worker.pid"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        client.register_plugin(kill_on_its_second_batch(str(marker)))
        table = run_campaign(setup, read_spec(spec_file, setup), tmp_path / "killed",
                             scheduler=cluster.scheduler_address)
    assert marker.exists(), "no worker was killed: none started a second batch"
    print(f"killed worker pid {marker.read_text()} as it started its second batch")
    assert_same_table(pq.read_table(table), reference_table, "after a killed worker")


def test_resume_skips_completed_runs(reference_table, setup, spec_file, tmp_path, capsys):
    from codegen.progress import Progress
    out = tmp_path / "resume"
    spec = read_spec(spec_file, setup)
    run_campaign(setup, spec, out, workers=1)
    parts = sorted((out / PARTS).glob("part-*.parquet"))
    removed = parts[::3]
    kept_rows = sum(pq.read_metadata(p).num_rows for p in parts) - sum(pq.read_metadata(p).num_rows for p in removed)
    for p in removed:
        p.unlink()
    (out / TABLE).unlink()
    capsys.readouterr()
    table = run_campaign(setup, spec, out, workers=1, progress=Progress())
    said = capsys.readouterr().out
    assert f"{kept_rows} already in" in said and f"{DRAWS * MODES - kept_rows} to run" in said, said
    assert_same_table(pq.read_table(table), reference_table, "resumed")
    with pytest.raises(UsageError, match="another spec"):
        run_campaign(setup, read_spec(spec_file, setup, runs=DRAWS + 1), out, workers=1)


def test_replay_reproduces_a_table_row_with_the_executable(reference_table, tmp_path):
    t = reference_table
    finite = np.array(t.column("finite").to_pylist())
    sat = np.array(t.column("saturated_s").to_pylist())
    k = int(np.argmax(np.where(finite, sat, -1)))      # a saturated run: every summary number non-trivial
    src = tmp_path / TABLE
    pq.write_table(t, src)
    proc = subprocess.run([sys.executable, "-m", "codegen", "run", "--replay", str(src), "--index", str(k),
                           "--out", str(tmp_path / "replay")], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0 and "the same numbers" in proc.stdout, proc.stdout[-2000:] + proc.stderr[-2000:]


@pytest.mark.parametrize("text,fragment", [
    ("seed = 1\nruns = 4\n[param]\nplant_fluid_scale = 1.5\n", "baked into the generated plant_step"),
    ("seed = 1\nruns = 4\n[param]\nwind = 1.5\n", "supported: " + ", ".join(PARAMETERS)),
    ("seed = 1\nruns = 4\n[param]\njitter = { dist = \"uniform\", low = 0.0, high = 2.0 }\n", "param.jitter.high"),
    ("seed = 1\nruns = 4\n[param]\nnoise_x2 = { dist = \"gamma\" }\n", "param.noise_x2.dist"),
    ("seed = 1\nruns = 4\n[param]\nnoise_x2 = { dist = \"normal\", mean = 0.0, std = 1.0 }\n",
     "draws reach"),
    ("seed = 1\nruns = 4\nmodes = [\"pd\"]\n", "field 'modes'"),
    ("seed = 1\nrun = 4\n", "misspelling of 'runs'"),
    ("seed = 1\nruns = 4\n[param]\njitter = 0.1\n[plot]\nmap = [\"jitter\", \"wind\"]\n", "plot.map"),
    ("seed = 1\nruns = 4\n[param]\njitter = 0.1\n[plot]\nmap = [[\"jitter\"], \"jitter\"]\n", "plot.map"),
    ("seed = 1\nruns = 4\n[scenario]\ntrajectory = \"nowhere.toml\"\n", "scenario.trajectory"),
    ("seed = 1\nruns = 4\n[scenario]\nduration = 0.2\n", "scenario.duration"),
])
def test_bad_spec_is_refused_by_field(setup, tmp_path, text, fragment):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ArmFileError) as err:
        read_spec(path, setup)
    assert fragment in str(err.value), str(err.value)


def test_bad_spec_on_the_command_line_is_one_line_and_writes_nothing(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("seed = 1\nruns = 4\n[param]\nplant_fluid_scale = 1.5\n")
    proc = subprocess.run([sys.executable, "-m", "codegen", "campaign", "--spec", str(path), "--out",
                           str(tmp_path / "out")], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert not (tmp_path / "out").exists()


def test_latin_hypercube_fills_every_stratum_and_random_draws_do_not_depend_on_the_count(setup, tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(SPEC)
    spec = read_spec(path, setup, runs=50)
    u = quantiles(spec)
    for j, name in enumerate(spec.params):
        strata = np.sort(np.floor(u[:, j] * 50).astype(int))
        assert np.array_equal(strata, np.arange(50)), f"{name}: Latin hypercube strata {strata} not each once"
    path.write_text(SPEC.replace("seed = 11", "seed = 11\nsampling = \"random\""))
    small, large = plan(read_spec(path, setup, runs=5)), plan(read_spec(path, setup, runs=40))
    assert small == large[:len(small)], "random draws of the first runs changed with the number of runs"


def test_a_task_with_the_reference_load_made_once_equals_controller_step_runs(setup, spec_file, tmp_path, monkeypatch):
    """A task makes the reference's P* once and runs controller_law with it (engine.uses_table): its
    results equal, to the bit, the same rows run with controller_step computing P* every period."""
    from codegen.campaign import engine
    from codegen.simulation.harness import prepare_loop
    spec = read_spec(spec_file, setup)
    loop = prepare_loop(setup, tmp_path, trajectory=spec.trajectory)
    np.save(tmp_path / "reference.npy", engine.cut_reference(loop.ref.matrix(), spec.duration))
    ctx = engine.Context(str(loop.exe.parent / "libuwh.so"), str(tmp_path / "reference.npy"), setup,
                         tuple(float(v) for v in loop.x0))
    rows = engine.plan(spec)[:12]
    assert engine.uses_table(setup)
    with_table = engine.run_batch(ctx, rows)
    monkeypatch.setattr(engine, "uses_table", lambda s: False)
    online = engine.run_batch(ctx, rows)
    for a, b in zip(with_table, online):
        for key in (k for k in a if k != engine.WALL):
            assert a[key] == b[key] or (a[key] != a[key] and b[key] != b[key]), \
                f"run {a['run']}, {key}: {a[key]!r} with the table vs {b[key]!r} online"
