"""Running a campaign on dask.distributed: batches of runs per task, Parquet parts, resume.

The client plans every run (``plan``: draw x mode, parameters and seeds from the spec alone),
builds the harness library once into OUT (workers load it from that path: a shared folder on a
cluster), and submits batches of ``spec.batch`` runs. Each finished batch is written by the client
as ``OUT/parts/part-<first run>.parquet`` (tmp + os.replace), so an interrupted campaign resumes
by skipping the runs found in parts (a part that cannot be read is moved to ``OUT/parts/corrupt/``
and its runs are run again); a worker that dies has its tasks rescheduled by Dask. The final table
``OUT/campaign.parquet`` (sorted by run, every run exactly once) is written atomically.
"""
from __future__ import annotations

import json
import logging
import os
import re
import shlex
import shutil
import signal
import socket
import sys
import threading
import time
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ..description.settings import Setup
from ..paths import UsageError
from ..progress import QUIET, Progress
from ..simulation.harness import prepare_loop
from . import library
from ..description.parameters import plant_entries, plant_vector
from ..model.plant import holding_current_function
from .spec import Spec, draws, mode_run, runtime_values, scenario_values, spec_setup

TABLE = "campaign.parquet"
MANIFEST = "campaign.json"
REFERENCE = "reference.npy"
PARTS = "parts"
CORRUPT = "corrupt"      # OUT/parts/corrupt/: parts that could not be read on resume (their runs are redone)
SCHEDULER = re.compile(r"((?P<scheme>[a-z]+)://)?(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(?P<port>[0-9]{1,5})")
SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")
LOCAL_HTTP = "127.0.0.1:0"  # the local scheduler's HTTP server (no dashboard): any free port, no warning if
                           # 8787 is taken by another cluster
PROBE_S = 5.0            # s, a TCP connect to --scheduler first: nothing listening is said at once, not after 20 s
TIME_TOL = 1e-9          # s, the reference is cut at t <= duration (+ this, relative)
WALL = "wall_s"          # s, a run's wall time: the one result column the library does not return
# a run's results: the library's summary (one source, library.SUMMARY_FIELDS) and the wall time
RESULT_COLUMNS = [(name, pa.bool_() if name == "finite" else pa.float64()) for name in (*library.SUMMARY_FIELDS, WALL)]


@dataclass(frozen=True)
class Context:
    """What every task needs (pickled with each task; paths must be readable by the workers)."""
    library: str          # libuwh.so
    reference: str        # reference.npy: the (cut) reference table, rows of REFERENCE_COLS doubles
    setup: Setup
    x0: tuple


def schema(spec: Spec, metadata: dict | None = None) -> pa.Schema:
    fields = [("run", pa.int64()), ("draw", pa.int64()), ("mode", pa.string()), ("seed", pa.int64())]
    fields += [(name, pa.float64()) for name in spec.params] + RESULT_COLUMNS
    return pa.schema(fields, metadata=metadata)


def plan(spec: Spec) -> list[dict]:
    """Every run of the campaign: run = draw * modes + mode index; a draw's parameters and fault
    seed are shared by its modes (paired comparison)."""
    values, m = draws(spec), len(spec.modes)
    rows = []
    for i in range(spec.runs):
        for j, run in enumerate(spec.modes):
            row = {"run": i * m + j, "draw": i, "mode": run.name, "seed": int(values["seed"][i])}
            row.update({name: float(values[name][i]) for name in spec.params})
            rows.append(row)
    return rows


@lru_cache(maxsize=4)
def _reference(path: str) -> np.ndarray:
    return np.load(path)


@lru_cache(maxsize=4)
def _holding(setup: Setup):
    """The current that holds the plant at rest, as a function of (q0, the plant's p)."""
    return holding_current_function(setup.arm, setup.scenario, plant_entries(setup))


def initial_state(ctx: Context, plant_p: list[float]) -> np.ndarray:
    """The loop's initial state for a run's plant coefficients: at rest on the reference's first
    point, held there by the current these coefficients need (the context's x0 for the defaults)."""
    x0 = np.array(ctx.x0)
    if plant_p == plant_vector(ctx.setup):
        return x0
    n = ctx.setup.arm.n
    x0[2 * n:] = np.array(_holding(ctx.setup)(x0[:n], plant_p)).ravel()
    return x0


def uses_table(setup: Setup) -> bool:
    """Whether a task computes the reference's load P* once (``library.Library.p_star_table``) and runs
    controller_law with it: the controller takes P* from the reference (load_from = "reference", not
    adaptive), so that controller_step would compute the same numbers from the same rows every period
    (tests/test_campaign.py checks the summaries equal)."""
    return setup.controller.load_from == "reference" and not setup.controller.adapt


def run_batch(ctx: Context, rows: list[dict]) -> list[dict]:
    """The task: each run of ``rows`` through the library; returns the rows with their results.
    A row may carry runtime parameters (``spec.runtime_values``): ``plant.<entry>``, the
    ``plant.*_scale`` factors and ``controller.<field>`` (the context's setup must have them
    runtime: ``spec.spec_setup``). The reference's P* is made once per task and controller p."""
    lib, ref = library.load(ctx.library), _reference(ctx.reference)
    out, tables = [], {}
    for row in rows:
        setup, faults = scenario_values(ctx.setup, row)
        p, plant_p = runtime_values(ctx.setup, row)
        start = time.perf_counter()
        table = None
        if uses_table(ctx.setup):
            table = tables.get(tuple(p))
            if table is None:
                table = tables[tuple(p)] = lib.p_star_table(ref, setup, p)
        result = lib.run(ref, setup, mode_run(row["mode"]), initial_state(ctx, plant_p), faults, p, plant_p, table)
        out.append({**row, **result, WALL: time.perf_counter() - start})
    return out


def _atomic_parquet(table: pa.Table, path: Path) -> None:
    tmp = path.with_name(path.name + ".tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)


def done_runs(out: Path, spec: Spec) -> tuple[dict[int, Path], dict[Path, str]]:
    """Run index -> part file, from the parts already written; and part -> why it cannot be used
    (truncated or empty, another schema, runs outside the plan or already in an earlier part)."""
    found, corrupt, want, planned = {}, {}, schema(spec), spec.runs * len(spec.modes)
    for part in sorted((out / PARTS).glob("part-*.parquet")):
        try:
            table = pq.read_table(part)
        except (OSError, pa.ArrowException) as exc:
            corrupt[part] = f"{type(exc).__name__}: {exc}"
            continue
        if not table.schema.equals(want):
            corrupt[part] = "not the columns of this campaign's parts"
            continue
        runs = table.column("run").to_pylist()
        if not runs or len(set(runs)) != len(runs) or any(not 0 <= r < planned or r in found for r in runs):
            corrupt[part] = "no runs, or runs outside the plan or already in another part"
        else:
            found.update(dict.fromkeys(runs, part))
    return found, corrupt


def kept_runs(out: Path) -> int:
    """The runs in the readable parts of OUT/parts (what an interrupted campaign keeps)."""
    count = 0
    for part in (Path(out) / PARTS).glob("part-*.parquet"):
        try:
            count += pq.read_metadata(part).num_rows
        except (OSError, pa.ArrowException):
            pass
    return count


def _set_aside(out: Path, corrupt: dict[Path, str]) -> None:
    """Moves each unusable part to OUT/parts/corrupt/ (kept for a post-mortem), saying so."""
    for part, why in corrupt.items():
        dest = out / PARTS / CORRUPT / part.name
        dest.parent.mkdir(exist_ok=True)
        k = 1
        while dest.exists():
            dest, k = dest.with_name(f"{part.name}.{k}"), k + 1
        shutil.move(str(part), dest)
        print(f"warning: {part}: unusable part ({why}): moved to {dest}; its runs are run again", file=sys.stderr)


def cut_reference(matrix: np.ndarray, duration: float | None) -> np.ndarray:
    """The reference rows up to ``duration`` (s); all of them without one."""
    if duration is None:
        return matrix
    return matrix[matrix[:, 0] <= duration * (1 + TIME_TOL)]


def _old_manifest(out: Path) -> dict:
    """OUT/campaign.json of the campaign to resume. Unreadable, it is refused rather than rebuilt: the
    parts carry no digest, so a rebuilt manifest could adopt runs of another spec's seed or draws."""
    path = out / MANIFEST
    try:
        old = json.loads(path.read_text())
        why = "" if isinstance(old, dict) and isinstance(old.get("digest"), str) else "no campaign digest in it"
    except FileNotFoundError:
        why = f"missing, though {out / PARTS} holds parts"
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        why = f"{type(exc).__name__}: {exc}"
    if why:
        raise UsageError(f"{path}: not a campaign manifest ({why}): which spec the runs in {out / PARTS} belong to "
                         f"is unknown: start over with rm -r {shlex.quote(str(out))} and the same command, or give "
                         f"another --out")
    return old


def _manifest(out: Path, spec: Spec, setup: Setup, arm_args: list[str]) -> dict:
    manifest = {"digest": spec.digest(), "arm_sha256": setup.arm.sha256, "runs": spec.runs,
                "modes": [r.name for r in spec.modes], "spec_path": str(spec.path), "arm_args": arm_args,
                "trajectory": str(spec.trajectory) if spec.trajectory else "", "duration": spec.duration,
                "failure_mm": spec.failure_mm, "map": list(spec.map_axes or ()), "spec": spec.text,
                "distributions": {name: d.kind for name, d in spec.params.items()},
                "jitter_step": setup.scenario.jitter_step}
    path = out / MANIFEST
    if path.exists() or any((out / PARTS).glob("part-*.parquet")):
        old = _old_manifest(out)
        before = old.get("jitter_step", "split")         # campaigns from before the option ran "split"
        if old.get("digest") == manifest["digest"] and before != manifest["jitter_step"]:
            raise UsageError(f"--out {out}: holds runs of this spec made with jitter_step = {before!r}, and this "
                             f"campaign runs {manifest['jitter_step']!r} (a late command as "
                             f"{'two plant steps' if before == 'split' else 'one step with the mean voltage'} there): "
                             f"set [scenario] jitter_step = {before!r} in the spec to resume them, or give another --out")
        if (old.get("digest"), old.get("arm_sha256")) != (manifest["digest"], manifest["arm_sha256"]):
            raise UsageError(f"--out {out}: holds a campaign of another spec, run count or arm "
                             f"({old.get('spec_path')}, "
                             f"{old.get('runs')} draws): give another --out, or delete {out} to start over")
    return manifest


@dataclass
class Connection:
    """A dask.distributed Client, the LocalCluster it started (None for --scheduler), and how long
    connecting took (s)."""
    client: object
    cluster: object
    start_s: float

    def close(self, quiet: bool = False) -> None:
        """``quiet`` (after a Ctrl-C): the tasks cancelled as the cluster closes are no errors to log."""
        disabled = logging.root.manager.disable
        if quiet:
            logging.disable(logging.CRITICAL)
        try:
            self.client.close()
            if self.cluster is not None:
                self.cluster.close()
        finally:
            logging.disable(disabled)


def check_scheduler(address: str) -> re.Match:
    """UsageError unless ``address`` reads as [SCHEME://]HOST:PORT (checked before connecting)."""
    m = SCHEDULER.fullmatch(address)
    if m is None or (m["scheme"] or "tcp") not in SCHEMES or not 1 <= int(m["port"]) <= 65535:
        raise UsageError(f"--scheduler {address!r}: not a Dask scheduler address: give tcp://HOST:PORT (scheme "
                         f"{', '.join(SCHEMES)}; port 1 to 65535), as printed by 'dask scheduler'")
    return m


def _probe(address: str, m: re.Match) -> None:
    """UsageError if nothing accepts a TCP connection at the address (ucx is not TCP: not probed)."""
    if m["scheme"] == "ucx":
        return
    try:
        socket.create_connection((m["host"].strip("[]"), int(m["port"])), timeout=PROBE_S).close()
    except OSError as exc:
        raise UsageError(f"--scheduler {address}: nothing answers there ({exc.strerror or exc or 'timed out'}): "
                         f"check the address (tcp://HOST:PORT) and that the scheduler runs") from None


def client_for(workers: int | None, scheduler: str | None) -> Connection:
    """A Client to the cluster at ``scheduler``, or to a new LocalCluster of ``workers``
    single-threaded worker processes (default: one per core)."""
    from distributed import Client
    start = time.monotonic()
    if scheduler:
        _probe(scheduler, check_scheduler(scheduler))
        try:
            client, cluster = Client(scheduler, timeout="20s"), None
        except (OSError, ValueError) as exc:
            raise UsageError(f"--scheduler {scheduler}: cannot reach a Dask scheduler there ({exc}): check the "
                             f"address (tcp://HOST:PORT) and that the scheduler runs") from None
    else:
        cluster = _local_cluster(workers or os.cpu_count() or 1)
        client = Client(cluster)
    return Connection(client, cluster, time.monotonic() - start)


def _local_cluster(workers: int):
    """A LocalCluster whose worker processes ignore SIGINT (they inherit the disposition at their
    start): a Ctrl-C in the terminal reaches the client alone, which stops them quietly."""
    from distributed import LocalCluster
    main = threading.current_thread() is threading.main_thread()
    handler = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                            silence_logs=logging.ERROR, scheduler_kwargs={"dashboard_address": LOCAL_HTTP})
    finally:
        if main:
            signal.signal(signal.SIGINT, handler)


def _bar(enabled: bool, total: int, done: int):
    if not enabled:
        return None
    from rich.progress import BarColumn, MofNCompleteColumn, Progress as Bar, TextColumn, TimeRemainingColumn
    bar = Bar(TextColumn("runs"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[rate]}"),
              TimeRemainingColumn())
    bar.start()
    bar.add_task("runs", total=total, completed=done, rate="")
    return bar


def run_campaign(setup: Setup, spec: Spec, out: Path, workers: int | None = None, scheduler: str | None = None,
                 progress: Progress = QUIET, arm_args: list[str] | None = None) -> Path:
    """Runs (or resumes) the campaign into ``out``; returns the path of the final table."""
    out = Path(out)
    setup = spec_setup(setup, spec.params, spec.step_for(setup))
    manifest = _manifest(out, spec, setup, arm_args or [])
    rows = plan(spec)
    done, corrupt = done_runs(out, spec) if (out / PARTS).is_dir() else ({}, {})
    todo = [r for r in rows if r["run"] not in done]
    connection = client_for(workers, scheduler) if todo else None   # a bad --scheduler: before anything is written
    interrupted = False
    try:
        _set_aside(out, corrupt)
        return _campaign(setup, spec, out, rows, done, todo, manifest, connection, progress)
    except KeyboardInterrupt:
        interrupted = True
        raise
    finally:
        if connection is not None:
            connection.close(quiet=interrupted)


def _campaign(setup, spec, out, rows, done, todo, manifest, connection, progress) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    loop = prepare_loop(setup, out, progress, trajectory=spec.trajectory)
    ref = cut_reference(loop.ref.matrix(), spec.duration)
    np.save(out / "reference.tmp.npy", ref)
    os.replace(out / "reference.tmp.npy", out / REFERENCE)
    manifest.update(periods=len(ref), settle_s=setup.scenario.settle)
    (out / (MANIFEST + ".tmp")).write_text(json.dumps(manifest, indent=2) + "\n")
    os.replace(out / (MANIFEST + ".tmp"), out / MANIFEST)
    (out / PARTS).mkdir(exist_ok=True)
    progress(f"{len(rows)} runs ({spec.runs} draws x {len(spec.modes)} modes, {len(ref)} periods each, "
             f"jitter_step {setup.scenario.jitter_step}): "
             f"{len(done)} already in {out / PARTS}, {len(todo)} to run")
    ctx = Context(str((loop.exe.parent / library.LIBRARY_NAME).resolve()), str((out / REFERENCE).resolve()),
                  setup, tuple(float(v) for v in loop.x0))
    part_schema = schema(spec)
    if todo:
        _run_todo(connection, ctx, todo, spec.batch, out, part_schema, progress, len(rows), len(done))
    return _finish(out, spec, rows, manifest, progress)


def _run_todo(connection, ctx, todo, batch, out, part_schema, progress, total, done) -> None:
    """Submits the batches, writes each part as it completes, and OUT/timing.json (s, runs/s)."""
    from distributed import as_completed
    client, ready = connection.client, time.monotonic()
    n_workers = len(client.scheduler_info(n_workers=-1)["workers"])
    progress(f"Dask: {n_workers} worker(s) at {client.scheduler.address}, {len(todo)} runs in "
             f"{-(-len(todo) // batch)} tasks of up to {batch}")
    batches = [todo[k:k + batch] for k in range(0, len(todo), batch)]
    futures = [client.submit(run_batch, ctx, b, pure=False) for b in batches]
    bar, count = _bar(progress.enabled, total, done), 0
    try:
        for future in as_completed(futures):
            try:
                result = future.result()
            except Exception as exc:
                raise RuntimeError(f"a campaign task failed: {type(exc).__name__}: {exc}; the {count} runs done are "
                                   f"kept in {out / PARTS}: run the same command again to resume") from None
            _atomic_parquet(pa.Table.from_pylist(result, schema=part_schema),
                            out / PARTS / f"part-{result[0]['run']:08d}.parquet")
            count += len(result)
            if bar is not None:
                bar.update(bar.task_ids[0], advance=len(result),
                           rate=f"{count / (time.monotonic() - ready):.1f} runs/s")
            future.release()
    finally:
        if bar is not None:
            bar.stop()
    run_s = time.monotonic() - ready
    timing = {"workers": n_workers, "runs": len(todo), "batch": batch, "cluster_start_s": connection.start_s,
              "run_s": run_s, "runs_per_s": len(todo) / run_s, "load_average_1min": os.getloadavg()[0]}
    (out / "timing.json.tmp").write_text(json.dumps(timing, indent=2) + "\n")
    os.replace(out / "timing.json.tmp", out / "timing.json")


def _finish(out: Path, spec: Spec, rows: list[dict], manifest: dict, progress: Progress) -> Path:
    parts = sorted((out / PARTS).glob("part-*.parquet"))
    table = pa.concat_tables([pq.read_table(p) for p in parts]) if parts else schema(spec).empty_table()
    runs = table.column("run").to_numpy()
    expected = np.array([r["run"] for r in rows])
    uniq, counts = np.unique(runs, return_counts=True)
    if len(uniq) != len(runs) or not np.array_equal(uniq, expected):
        raise RuntimeError(f"{out / PARTS}: {len(runs)} rows for {len(expected)} runs, {int((counts > 1).sum())} "
                           f"repeated, {len(np.setdiff1d(expected, uniq))} missing: delete {out / PARTS} and run again")
    table = table.sort_by("run")
    meta = {b"uwcodegen.manifest": json.dumps(manifest).encode()}
    table = table.replace_schema_metadata(meta)
    _atomic_parquet(table, out / TABLE)
    progress(f"wrote {out / TABLE} ({table.num_rows} runs)")
    return out / TABLE


def read_table(path) -> tuple[pa.Table, dict]:
    """A campaign table and the manifest stored with it (spec, arm, duration, ...)."""
    path = Path(path)
    try:
        table = pq.read_table(path)
    except (OSError, pa.ArrowException) as exc:
        raise UsageError(f"{path}: not a campaign table ({exc}): give OUT/{TABLE} of a finished campaign") from None
    meta = (table.schema.metadata or {}).get(b"uwcodegen.manifest")
    try:
        manifest = json.loads(meta) if meta is not None else None
    except ValueError:
        manifest = None
    if not isinstance(manifest, dict):
        raise UsageError(f"{path}: has no campaign manifest: give OUT/{TABLE} written by 'campaign'")
    return table, manifest
