"""The command line: argument parsing and dispatch to one module per command.

Every command takes an optional arm file (default: the built-in PUMA arm) and --out; errors in
the arguments, the arm file or the tools are one line on stderr and exit status 2, a failed build
or run exit status 1.
"""
from __future__ import annotations

import argparse
import shlex
import shutil
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path

from ..version import __version__
from ..description.load import load_setup
from ..description.schema import ArmFileError
from ..embedded import REPORT_STAGES
from ..export.ir import UnsupportedOperation
from ..extras import require_all
from ..paths import DEFAULT_ARM, ToolMissing, UsageError
from ..progress import Progress

DESCRIPTION = ("Generate the underwater inverse dynamics and the per-drive observer and correction "
               "laws of a manipulator as dependency-free C, and check them in closed loop.")
EPILOG = "Run '%(prog)s COMMAND --help' for a command's options."
INTERRUPTED = 130        # exit status after a Ctrl-C (128 + SIGINT, as a shell reports it)


def load(path: str | None, hydro: str | None = None, trajectory: str | None = None, limits: bool = False):
    """The arm file's (or URDF's) Setup with the controller settings it does not give derived along
    ``trajectory`` (model.settings_rules); the built-in arm's known triangle-inequality warnings are
    silenced. Cylinders derived from a URDF's collision geometry and derived settings are printed.
    ``limits``: refuse a trajectory outside the joint limits (run, faults, report)."""
    from ..model.settings_rules import describe
    from ..simulation.derived import derive_for
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        setup = load_setup(Path(path) if path else DEFAULT_ARM, hydro)
    if path is not None:                 # the built-in arm's published inertias are known to warn
        for w in caught:
            print(f"warning: {w.message}", file=sys.stderr)
    for link, c in setup.derived.items():
        print(f"derived cylinder of {link}: r = {c['radius']:.4f} m, l = {c['length']:.4f} m, origin "
              f"{tuple(round(x, 4) for x in c['origin'])}, axis {tuple(round(x, 4) for x in c['axis'])} ({c['how']})")
    setup = derive_for(setup, trajectory, limits)
    if setup.derived_controller:
        print(describe(setup.derived_controller))
    return setup


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


def _out_file(out: str, default_name: str) -> Path:
    """--out as a folder (DIR/default_name), or as a .json file path (accepted as before)."""
    path = Path(out)
    if path.suffix == ".json":
        return path
    if path.exists() and not path.is_dir():
        raise UsageError(f"--out {path}: exists and is not a folder; give a folder path")
    return path / default_name


def _out_dir(out: str) -> Path:
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise UsageError(f"--out {path}: exists and is not a folder; give a folder path")
    return path


def _cmd_generate(args) -> int:
    from .generate import generate
    if args.target != "fmu" and args.fmi != 2:
        raise UsageError("--fmi goes with --target fmu")
    for path in generate(load(args.arm_file, args.hydro), args.out, args.precision, args.target, args.fmi):
        print(f"wrote {path}")
    return 0


def _cmd_run(args) -> int:
    from .run import main_job, replay
    if args.joint_log:                   # the joints prescribed: no controller, no settings to derive
        from .hang_run import main_response
        setup = load_setup(Path(args.arm_file) if args.arm_file else DEFAULT_ARM, args.hydro)
        if setup.vehicle is None:
            raise UsageError(f"--joint-log: {setup.arm.source} has no [vehicle] section")
        main_response(setup, Path(args.joint_log), _out_dir(args.out), imu=args.imu, start=args.start)
        return 0
    if args.imu or args.start != "trim":
        raise UsageError("--imu and --start go with --joint-log (the replay of a recorded joint motion)")
    if (args.replay is None) != (args.index is None):
        raise UsageError("--replay and --index go together: --replay OUT/campaign.parquet --index RUN")
    if args.replay is not None and args.trajectory:
        raise UsageError("--replay and --trajectory: give one (a replayed run follows the trajectory of its "
                         "campaign, recorded in the table)")
    if args.replay is not None:
        require_all("campaign", "run --replay")
    setup = load(args.arm_file, args.hydro, args.trajectory, limits=True)
    if args.replay is not None:
        return replay(setup, args.replay, args.index, _out_dir(args.out))
    if args.vehicle or args.passive:
        from .hang_run import main_hang
        if setup.vehicle is None:
            raise UsageError(f"--vehicle: {setup.arm.source} has no [vehicle] section (example: "
                             "examples/vehicles/puma3_hang.toml)")
        main_hang(setup, _out_dir(args.out), args.trajectory, passive=args.passive)
        return 0
    summary = main_job(setup, _out_dir(args.out), trajectory=args.trajectory)
    different = {k: v["first_difference"] for k, v in summary["runs"].items() if not v["bit_identical"]}
    if different:
        first = next(iter(different.values()))
        print(f"error: C and Python differ in {', '.join(different)} (first: t = {first['t_s']:g} s, column "
              f"{first['column']}, by {first['difference']:.3g}): the C harness or the generated C does not compute "
              "what the Python reference does; the logs are in --out", file=sys.stderr)
        return 1
    return 0


def _report_path(path: str | None, option: str) -> None:
    if path and Path(path).is_dir():
        raise UsageError(f"{option} {path}: is a folder; give the report file's path (e.g. {Path(path) / 'check.xml'})")


def _cmd_check(args) -> int:
    from ..simulation.derived import check_limits
    from ..simulation.trajectory import reference
    from .check import run_checks, subject
    from .check_report import print_table, write_reports
    _report_path(args.junit, "--junit")
    _report_path(args.json, "--json")
    budgets = {"flash_bytes": args.flash_budget, "stack_bytes": args.stack_budget}
    setup = load(args.arm_file, args.hydro)        # as generate loads it: the settings the folder was made with
    s = subject(setup, Path(args.generated), _arm_args(args), args.target, args.precision)
    full_c = args.level == "full" and s.target == "c"
    for given, option in ((args.trajectory, "--trajectory"), (args.flash_budget, "--flash-budget"),
                          (args.stack_budget, "--stack-budget"), ("m4f" in args.require, "--require m4f")):
        if given and not full_c:
            raise UsageError(f"{option}: goes with --level full on a C folder (the loop and m4f checks)")
    if "st" in args.require and not (full_c or s.target == "st"):
        raise UsageError("--require st: the st check runs with --level full (or on a Structured Text folder)")
    if full_c and s.precision == "double":            # a path the loop cannot follow fails before minutes of builds
        check_limits(setup, reference(setup, args.trajectory), str(args.trajectory or "the paper's path"))
    results = run_checks(s, args.level, args.trajectory, set(args.require), budgets, Progress())
    print_table(results)
    for path in write_reports(results, setup.arm.name, str(s.folder), args.level, args.junit, args.json):
        print(f"wrote {path}")
    return 1 if any(r.status == "fail" for r in results) else 0


def _cmd_hang_plan(args) -> int:
    from .hang_plan import hang_plan
    setup = load(args.arm_file, args.hydro)
    out = Path(args.out) if args.out else Path("results") / (Path(args.trajectory).stem + "_hang.toml")
    out.parent.mkdir(parents=True, exist_ok=True)
    r = hang_plan(setup, args.trajectory, args.margin, out, args.method)
    print(f"{r['method']}: {r['duration_before_s']:g} s -> {r['duration_after_s']:g} s; peak thrust "
          f"share {r['demand_before']:.3f} -> {r['demand_after']:.3f} (margin {r['margin']:g}, static "
          f"{r['static']:.3f}); wrote {out} and {out.with_suffix('.csv')}")
    return 0


def _cmd_faults(args) -> int:
    from ..simulation.faults import FAULT_CASES
    from .faults import run_faults
    names = [c.name for c in FAULT_CASES]
    if args.only and args.only not in names:
        raise UsageError(f"--only {args.only}: unknown fault case; choose one of {', '.join(names)}")
    cases = tuple(c for c in FAULT_CASES if not args.only or c.name == args.only)
    out = _out_dir(args.out)
    setup = load(args.arm_file, args.hydro, args.trajectory, limits=True)
    summary = run_faults(setup, out, cases, trajectory=args.trajectory, nominal_mm=args.nominal_mm)
    print(f"wrote {out}/faults.json")
    if summary["failed"]:
        print(f"failed (out of bound, a non-finite voltage or C != Python): {', '.join(summary['failed'])}",
              file=sys.stderr)
    return 1 if summary["failed"] else 0


def _arm_args(args) -> list[str]:
    """The arm arguments as given, for the replay commands a campaign prints."""
    return ([args.arm_file] if args.arm_file else []) + (["--hydro", args.hydro] if args.hydro else [])


def _cmd_campaign(args) -> int:
    require_all("campaign", "campaign")
    from .campaign import campaign
    if args.workers is not None and args.scheduler:
        raise UsageError("--workers and --scheduler: give one (--workers sizes a LocalCluster; a cluster at "
                         "--scheduler has its own workers)")
    setup = load(args.arm_file, args.hydro)
    out = _out_dir(args.out)
    try:
        summary = campaign(setup, args.spec, out, args.runs, args.workers, args.scheduler, _arm_args(args))
    except KeyboardInterrupt:
        from ..campaign.engine import PARTS, kept_runs
        print(f"interrupted: {kept_runs(out)} runs kept in {out / PARTS}; resume with: {args.command_line}",
              file=sys.stderr)
        return INTERRUPTED
    return 0 if summary["runs"] else 1


def _quantile(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number in (0, 1], got {text!r}") from None
    if not 0.0 < value <= 1.0:
        raise argparse.ArgumentTypeError(f"expected a number in (0, 1] (0.95: p95), got {value}")
    return value


def _cmd_tune(args) -> int:
    require_all("campaign", "tune")
    from .tune import run_tune
    if args.workers is not None and args.scheduler:
        raise UsageError("--workers and --scheduler: give one (--workers sizes a LocalCluster; a cluster at "
                         "--scheduler has its own workers)")
    setup = load(args.arm_file, args.hydro, args.trajectory, limits=True)
    run_tune(setup, args, _out_dir(args.out))
    return 0


def _cmd_report(args) -> int:
    from .report import embedded_report, print_report
    out = _out_file(args.out, "embedded.json")
    setup = load(args.arm_file, args.hydro, args.trajectory, limits=True)
    print_report(embedded_report(setup, out, args.vectors, not args.no_analysis,
                                 trajectory=args.trajectory, stages=args.only or REPORT_STAGES))
    print(f"wrote {out}")
    return 0


def _cmd_bench(args) -> int:
    from .bench import print_bench, run_bench
    out = _out_file(args.out, "bench.json")
    with tempfile.TemporaryDirectory() as tmp:     # only out and scaling.png beside it are written
        result = run_bench(load(args.arm_file, args.hydro), Path(tmp), args.quick)
        out.parent.mkdir(parents=True, exist_ok=True)
        shutil.move(str(Path(tmp) / "bench.json"), out)
        shutil.move(str(Path(tmp) / "scaling.png"), out.parent / "scaling.png")
    print_bench(result)
    print(f"wrote {out} and {out.parent / 'scaling.png'}")
    return 0


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {value}")
    return value


def _cmd_identify(args) -> int:
    from .identify import print_identification, run_identify
    setup = load(args.arm_file, args.hydro)
    out = _out_dir(args.out)
    print_identification(run_identify(setup, args, out))
    print(f"wrote {out}/{setup.arm.name}_identified.toml, identification.json, identification.png")
    return 0


def _cmd_identify_rig(args) -> int:
    from .identify_rig import run_identify_rig
    setup = load_setup(Path(args.arm_file) if args.arm_file else DEFAULT_ARM, args.hydro)
    run_identify_rig(setup, Path(args.arm_file) if args.arm_file else DEFAULT_ARM, args.hydro, args.trials,
                     args.trial, _out_dir(args.out))
    return 0


def _cmd_excite(args) -> int:
    from .identify import run_excite
    setup = load(args.arm_file, args.hydro)
    out = Path(args.out or f"results/{setup.arm.name}_excitation.toml")
    if out.is_dir():
        raise UsageError(f"--out {out}: is a folder; give the trajectory file's path (e.g. {out}/excitation.toml)")
    print(f"wrote {run_excite(setup, args.duration, out, args.seed)}")
    return 0


def _cmd_publish(args) -> int:
    from .publish import publish
    for path in publish(load(args.arm_file, args.hydro), _out_dir(args.out)):
        print(f"wrote {path}")
    return 0


def parser(prog: str | None = None) -> argparse.ArgumentParser:
    from ..simulation.closed_loop import RUNS
    from ..simulation.faults import FAULT_CASES
    p = argparse.ArgumentParser(prog=prog, description=DESCRIPTION, epilog=EPILOG)
    p.add_argument("--version", action="version", version=f"uwcodegen {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def command(name: str, help_text: str, out_default: str | None, out_help: str):
        c = sub.add_parser(name, help=help_text, description=help_text)
        c.add_argument("arm_file", nargs="?", help="arm description (TOML) or URDF; default: the built-in puma3 arm")
        c.add_argument("--hydro", help="hydrodynamics sidecar (TOML) of a URDF arm")
        c.add_argument("--out", default=out_default, help=out_help)
        return c

    g = command("generate", "generate C (microcontroller), Structured Text (PLC) or FMUs for an arm file", None,
                "output folder (default: generated/<arm name>[_st|_fmu][_float] in the current folder)")
    g.add_argument("--target", choices=("c", "st", "fmu"), default="c",
                   help="c: C99 (NAME.h, NAME.c, CMakeLists.txt); st: IEC 61131-3 Structured Text "
                        "(NAME.st) and PLCopen TC6 XML (NAME.xml); fmu: NAME_plant.fmu and NAME_controller.fmu, "
                        "FMI co-simulation units of the generated C (needs FMPy: pip install fmpy)")
    g.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version of --target fmu (default 2)")
    g.add_argument("--precision", choices=("double", "float"), default="double",
                   help="real type: double / LREAL, or float / REAL (single-precision literals and libm only)")
    g.set_defaults(func=_cmd_generate)
    r = command("run", "the main job: generate, build, simulate the paper's runs in C and Python, compare, plot",
                "results", "output folder (default: results)")
    r.add_argument("--results", dest="out", help=argparse.SUPPRESS)     # the option's former name
    trajectory_help = ("trajectory file (TOML: kind = \"joint\", waypoints = [[t, q_0, ...], ...] or kind = "
                       "\"cartesian\", [[t, x, y, z], ...]); default: the paper's path (3-joint arms)")
    r.add_argument("--trajectory", help=trajectory_help)
    r.add_argument("--replay", metavar="TABLE", help="replay one run of a campaign table (OUT/campaign.parquet) "
                   "with the uwharness executable and compare its numbers with the table's")
    r.add_argument("--index", type=int, metavar="RUN", help="the run (column 'run') to replay")
    r.add_argument("--vehicle", action="store_true", help="hang mode: the four runs on the arm file's [vehicle] "
                   "holding station, against the fixed base (Python loop): OUT/hang_summary.json, hang.png")
    r.add_argument("--passive", action="store_true", help="with --vehicle: also the runs with the thrusters off")
    r.add_argument("--joint-log", metavar="CSV", help="the passive vehicle's response to a recorded "
                   "joint motion -> OUT/vehicle_response.csv (pose, gyro, accelerometer): the columns the arm file's "
                   "[log] table maps, or without one a CSV with the header t,q0,... (s, rad | m)")
    r.add_argument("--imu", metavar="CSV", help="with --joint-log: the trial's IMU file ([log.imu] maps it); "
                   "--start recorded starts from its attitude and rates")
    r.add_argument("--start", choices=("trim", "recorded"), default="trim", help="with --joint-log: start at rest "
                   "at the model's trim (default) or at the attitude and rates the IMU recorded at the log's start")
    r.set_defaults(func=_cmd_run)
    h = command("hang-plan", "re-time a trajectory so that the vehicle's thrusters can hold station against the arm",
                None, "re-timed trajectory file (default: results/STEM_hang.toml); OUT.csv next to it: wrench, thrusts")
    h.add_argument("--trajectory", required=True, help=trajectory_help)
    h.add_argument("--margin", type=float, default=0.8, help="largest share of each thruster's limit (default 0.8)")
    h.add_argument("--method", choices=("toppra", "uniform"), default="toppra", help="toppra (default): the "
                   "time-optimal re-timing (plan extra); uniform: the smallest uniform slow-down")
    h.set_defaults(func=_cmd_hang_plan)
    f = command("faults", "the closed loop under sensor, payload, friction, saturation and delay faults",
                "results", "output folder (default: results)")
    f.add_argument("--results", dest="out", help=argparse.SUPPRESS)
    f.add_argument("--only", help="run one fault case by name: " + ", ".join(c.name for c in FAULT_CASES))
    f.add_argument("--trajectory", help=trajectory_help)
    f.add_argument("--nominal-mm", type=_positive_float, help="the arm's fault-free max gripper error you "
                   "expect (mm, e.g. from an accepted run): the bounds scale with it and the fault-free case is "
                   "judged too (default: the built-in arm's 1.171 mm on the built-in arm and the paper's path; "
                   "elsewhere the bounds scale with the measured one). Exit 1 when a case fails")
    f.set_defaults(func=_cmd_faults)
    b = command("bench", "per-call times, op counts, peers, closed-loop speed, scaling", "results",
                "output folder for bench.json and scaling.png (default: results)")
    b.add_argument("--quick", action="store_true", help="reduced setting (fewer repeats, small scaling grid)")
    b.set_defaults(func=_cmd_bench)
    e = command("report", "Cortex-M4F size, stack, ops, emulated run and static analysis", "results",
                "output folder for embedded.json (default: results)")
    e.add_argument("--vectors", type=_positive_int, default=1000, help="recorded controller calls to compare")
    e.add_argument("--no-analysis", action="store_true", help="skip cppcheck/MISRA and gcc -fanalyzer")
    e.add_argument("--only", action="append", choices=REPORT_STAGES, metavar="STAGE",
                   help="run only this section (repeatable): " + ", ".join(REPORT_STAGES) + " (default: all)")
    e.add_argument("--trajectory", help=trajectory_help)
    e.set_defaults(func=_cmd_report)
    c = command("campaign", "a robustness campaign: thousands of closed-loop runs on Dask (local or a cluster)",
                "results/campaign", "output folder (default: results/campaign): campaign.parquet, summary, plots")
    c.add_argument("--spec", required=True,
                   help="campaign spec (TOML; example: examples/campaigns/puma3_robustness.toml)")
    c.add_argument("--runs", type=_positive_int, help="parameter draws (each runs in every mode of the spec); "
                   "default: the spec's 'runs'")
    c.add_argument("--workers", type=_positive_int, help="worker processes of the local Dask cluster (default: "
                   "one per core)")
    c.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler (tcp://HOST:PORT) instead "
                   "of a local cluster; OUT must be on a folder its workers can read")
    c.set_defaults(func=_cmd_campaign)
    t = command("tune", "tune the controller settings of one mode on a campaign of draws (Optuna TPE on Dask)",
                "results/tune", "output folder (default: results/tune): tuned.toml, trials.parquet, tuning.json, "
                "objective.png, tuning.db (resume)")
    t.add_argument("--trajectory", required=True, help=trajectory_help)
    t.add_argument("--spec", help="campaign spec of the draws (TOML, as for 'campaign'); default: a built-in spec "
                   "(fluid scale, friction step, payload, noise, encoder, jitter; 50 draws)")
    t.add_argument("--trials", type=_positive_int, default=200, help="Optuna trials (default 200)")
    t.add_argument("--runs", type=_positive_int, help="draws per trial (default: the spec's)")
    t.add_argument("--held-out-runs", type=_positive_int, help="held-out draws (default: as many as training)")
    t.add_argument("--mode", default="extended_observer", choices=[r.name for r in RUNS],
                   help="the controller mode tuned (default extended_observer)")
    t.add_argument("--quantile", type=_quantile, default=0.95, help="objective: this quantile of the draws' max "
                   "gripper error (default 0.95; 1: the worst)")
    t.add_argument("--seed", type=int, default=0, help="the sampler's seed (default 0)")
    t.add_argument("--no-prune", action="store_true", help="run every trial's draws to the end (default: Optuna's "
                   "MedianPruner stops a trial whose first draws are already worse than the median)")
    t.add_argument("--workers", type=_positive_int, help="worker processes of the local Dask cluster")
    t.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler (tcp://HOST:PORT)")
    t.set_defaults(func=_cmd_tune)
    i = command("identify", "fit the fluid and drive coefficients to a logged run (bounded least squares)",
                "results/identify", "output folder (default: results/identify): NAME_identified.toml, "
                "identification.json, identification.png")
    i.add_argument("--log", required=True, help="a run CSV of 'run' (OUT/<run>.csv) or a recorded-arm CSV "
                   "(t [s], q<i> [rad|m], I<i> [A], optional x2<i> [rad/s], u<i> [V]; docs/identification.md)")
    i.add_argument("--window", metavar="T0:T1", help="fit window, s (default: the first 70 %% of the log)")
    i.add_argument("--holdout", metavar="T0:T1", help="held-out window, s (default: the log outside the fit window)")
    i.set_defaults(func=_cmd_identify)
    ir = command("identify-rig", "fit the vehicle's restoring terms, rotational damping, added inertia and clock "
                 "offset to recorded pool trials (the arm moving, the vehicle floating)", "results/rig",
                 "output folder (default: results/rig): NAME_identified.hydro.toml, rig_identification.json, "
                 "rig_identification.png")
    ir.add_argument("--trials", required=True, metavar="FILE", help="trials file: [[trial]] tables of name, "
                    "joint_states, imu, mocap (paths relative to it) and start_time (s; absent: a baseline)")
    ir.add_argument("--trial", action="append", metavar="NAME", help="fit only these trials (repeatable; "
                    "default: every trial of the file)")
    ir.set_defaults(func=_cmd_identify_rig)
    x = command("excite", "an excitation trajectory for identification: a Fourier series per joint with the "
                "identified coefficients' variances minimised within the joint limits", None,
                "trajectory file to write (default: results/NAME_excitation.toml)")
    x.add_argument("--duration", type=_positive_float, required=True, help="s, one period of the series")
    x.add_argument("--seed", type=int, default=0, help="seed of the optimiser's starts (default 0)")
    x.set_defaults(func=_cmd_excite)
    k = sub.add_parser("check", help="CI: is a generated folder what the arm file generates, and does it compute "
                       "what the model does? exit 0 pass, 1 a check fails, 2 bad usage",
                       description="Check a committed generated folder: stale (regenerated with its recorded options "
                       "and compared file by file), numerics (compiled with CC/CFLAGS, every function against "
                       "CasADi); --level full adds the closed loop C vs Python, the Cortex-M4F flash and stack, "
                       "and the Structured Text through matiec. Exit 0 when all pass, 1 when one fails, 2 for "
                       "bad usage or input.")
    k.add_argument("arm_file", nargs="?", help="the arm description (TOML) or URDF the folder was generated from; "
                   "default: the built-in puma3 arm")
    k.add_argument("--hydro", help="hydrodynamics sidecar (TOML) of a URDF arm")
    k.add_argument("--generated", required=True, metavar="DIR", help="the generated folder to check (C or ST)")
    k.add_argument("--trajectory", help="with --level full: the path of the closed loop; " + trajectory_help)
    k.add_argument("--level", choices=("quick", "full"), default="quick", help="quick (default): stale and "
                   "numerics; full: also the closed loop, the M4F sizes and the Structured Text")
    k.add_argument("--target", choices=("c", "st"), help="expect a folder of this target (default: as its header records)")
    k.add_argument("--precision", choices=("double", "float"), help="expect this precision (default: as recorded)")
    k.add_argument("--flash-budget", type=_positive_int, metavar="BYTES", help="with --level full: fail when the "
                   "firmware file's flash on the Cortex-M4F exceeds it")
    k.add_argument("--stack-budget", type=_positive_int, metavar="BYTES", help="with --level full: fail when a "
                   "function's stack on the Cortex-M4F exceeds it")
    k.add_argument("--require", action="append", choices=("st", "m4f"), default=[], help="fail instead of "
                   "skipping when the tool of this check (matiec; the ARM cross compiler) is missing (repeatable)")
    k.add_argument("--junit", metavar="FILE", help="write the results as JUnit XML")
    k.add_argument("--json", metavar="FILE", help="write the results as JSON")
    k.set_defaults(func=_cmd_check)
    u = command("publish", "regenerate the docs' figures and tables (run, faults, report, bench)",
                "docs/figures", "tracked folder for the JSON summaries and PNGs (default: docs/figures)")
    u.set_defaults(func=_cmd_publish)
    return p


def main(argv=None, prog: str | None = None) -> int:
    from ..simulation.trajectory import TrajectoryError
    p = parser(prog)
    argv = sys.argv[1:] if argv is None else list(argv)
    args = p.parse_args(argv)
    args.command_line = f"{p.prog} {shlex.join(argv)}"     # the resume command after a Ctrl-C
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return INTERRUPTED
    except (ArmFileError, UsageError, TrajectoryError, ToolMissing, UnsupportedOperation) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except (RuntimeError, subprocess.CalledProcessError) as exc:   # a build or a run that failed
        print(f"error: {exc}", file=sys.stderr)
        return 1
