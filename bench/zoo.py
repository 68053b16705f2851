"""The zoo: every manipulator arm that loads from example-robot-data, plus the project's examples, in
water with every controller setting derived (docs/new-arm.md, "The zoo"). Per arm: a derived sidecar
(name, water, the chain), a seeded joint trajectory inside its limits, and the four runs of the paper
(PID / SACD / SACD + observers / extended SACD + observers) in the Python loop (the C loop equals it
bit for bit: tests/test_features.py, tests/test_closed_loop.py), with the share of periods in which
an observer sits at its switching bound; optionally ``tune`` where the defaults fall short.

    python bench/zoo.py [--label after] [--only NAME ...] [--fast] [--tune] [--out docs/figures/zoo.json]
The tables of docs/new-arm.md are rendered from OUT (codegen/doc_tables.py: zoo, zoo_tune).

``--label before`` with PYTHONPATH at an earlier checkout measures its rules on the same arms and
trajectories (the chain and the trajectory come from this file; an arm the earlier code refuses is
recorded with its message). Results merge into OUT by label and arm.
"""
from __future__ import annotations

import argparse
import hashlib
import importlib.metadata
import json
import math
import sys
import tempfile
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
OUT = REPO / "docs" / "figures" / "zoo.json"
RUN_NAMES = ("pid", "sacd", "sacd_observer", "extended_observer")

# the test's three criteria (tests/test_zoo.py), max gripper error after scenario.settle
OBSERVER_SLACK = 1.10     # SACD + observers <= this x SACD alone
EXTENDED_GAIN = 3.0       # extended SACD + observers <= PID / this, and <= SACD alone


@dataclass(frozen=True)
class ZooArm:
    """One arm of the zoo: a URDF of example-robot-data (path under its robots/ folder) with the
    chain to use, or an arm file of the project (``arm_file``, relative to the checkout)."""
    name: str
    urdf: str = ""
    base: str = ""
    tip: str = ""
    lock: dict = field(default_factory=dict)
    arm_file: str = ""
    strip_controller: bool = False     # an arm file's [controller] values removed: the rules derive them
    fast: bool = False                 # in the test's subset (few joints or a small model)


ARMS = (
    # project examples
    ZooArm("puma3_derived", arm_file="codegen/description/arms/puma3.toml", strip_controller=True, fast=True),
    ZooArm("cartesian4", arm_file="examples/arms/cartesian4.toml", fast=True),
    # example-robot-data: serial arms
    ZooArm("ur3", "ur_description/urdf/ur3_robot.urdf"),
    ZooArm("ur5", "ur_description/urdf/ur5_robot.urdf", fast=True),
    ZooArm("ur10", "ur_description/urdf/ur10_robot.urdf"),
    ZooArm("panda", "panda_description/urdf/panda.urdf", tip="panda_link7"),
    ZooArm("kinova", "kinova_description/robots/kinova.urdf", tip="j2s6s200_link_6"),
    ZooArm("xarm7", "xarm_description/urdf/xarm7.urdf"),
    ZooArm("z1", "z1_description/urdf/z1.urdf", tip="link06"),
    ZooArm("so100", "so_arm_description/urdf/so100.urdf", tip="gripper", fast=True),
    ZooArm("so101", "so_arm_description/urdf/so101.urdf", tip="gripper_link", fast=True),
    ZooArm("talos_left_arm", "talos_data/robots/talos_left_arm.urdf", tip="arm_left_7_link"),
    ZooArm("baxter_left_arm", "baxter_description/urdf/baxter.urdf", base="torso", tip="left_wrist"),
    ZooArm("tiago_arm", "tiago_description/robots/tiago_no_hand.urdf", base="torso_lift_link", tip="arm_7_link"),
    ZooArm("pr2_right_arm", "pr2_description/urdf/pr2.urdf", base="torso_lift_link", tip="r_wrist_roll_link"),
    ZooArm("double_pendulum", "double_pendulum_description/urdf/double_pendulum.urdf", fast=True),
    ZooArm("twodofs", "asr_twodof_description/urdf/TwoDofs.urdf", fast=True),
    ZooArm("finger_edu", "finger_edu_description/robots/finger_edu.urdf", fast=True),
    ZooArm("hextilt_arm5", "hextilt_description/urdf/hextilt_flying_arm_5.urdf", base="flying_arm_5__base_link"),
    ZooArm("centauro_arm1", "centauro_description/urdf/centauro.urdf", base="torso_2", tip="arm1_6"),
    ZooArm("romeo_left_arm", "romeo_description/urdf/romeo_small.urdf", base="torso", tip="LWristYawLink"),
    ZooArm("icub_left_arm", "icub_description/robots/icub_reduced.urdf", base="chest", tip="l_wrist_1"),
    ZooArm("talos_full_right_arm", "talos_data/robots/talos_full_v2.urdf", base="torso_2_link",
           tip="arm_right_7_link"),
)


@dataclass(frozen=True)
class Variant:
    """Another new user than the main table's: other trajectories (``seed`` suffix of the arm's name),
    other drives or another control period (``sidecar``, appended to every URDF arm's sidecar; the
    project's arm files are then left out), or another damping ratio for the rules (``zeta_min``,
    settings_rules.ZETA_MIN: the design choice of docs/model.md §15)."""
    seed: str = ""
    sidecar: str = ""
    zeta_min: float | None = None


VARIANTS = {"after": Variant(), "seed_b": Variant(seed="/b"),
            "drive_J": Variant(sidecar="[drive]\nJ = 3e-4\ni_p = 50.0\n"),        # heavier rotor, lower gear
            "drive_L": Variant(sidecar="[drive]\nL = 0.005\n"),                    # slower electrical pole, R/L 40 1/s
            "drive_kg": Variant(sidecar="[drive]\nk_g = 10.0\nR = 0.5\n"),          # weaker amplifier, R/L 250 1/s
            "period": Variant(sidecar="[controller]\ncontrol_period = 5e-4\n"),   # 2 kHz
            "zeta_0.1": Variant(zeta_min=0.1), "zeta_0.15": Variant(zeta_min=0.15), "zeta_0.3": Variant(zeta_min=0.3)}


def robots_dir() -> Path | None:
    """example-robot-data's robots/ folder, or None when the package is not installed."""
    try:
        files = importlib.metadata.files("example-robot-data") or []
    except importlib.metadata.PackageNotFoundError:
        return None
    for f in files:
        parts = Path(str(f)).parts
        if "robots" in parts and str(f).endswith(".urdf"):
            path = Path(f.locate())
            return Path(*path.parts[:len(path.parts) - len(parts) + parts.index("robots") + 1])
    return None


def sidecar_text(arm: ZooArm) -> str:
    """The short sidecar a new user writes: a name, water, the chain."""
    text = f'name = "{arm.name}"\n[fluid]\nmedium = "water"\n'
    if arm.base or arm.tip:
        text += "[chain]\n" + "".join(f'{k} = "{v}"\n' for k, v in (("base", arm.base), ("tip", arm.tip)) if v)
    if arm.lock:
        text += "[chain.lock]\n" + "".join(f"{k} = {v}\n" for k, v in arm.lock.items())
    return text


def load(arm: ZooArm, folder: Path, extra: str = ""):
    """The arm's Setup (its file's settings; nothing derived yet); ``extra``: appended to a sidecar."""
    from codegen.description.load import load_setup
    if arm.arm_file:
        path = REPO / arm.arm_file
        if arm.strip_controller:
            import tomllib
            from codegen.description.settings import DERIVED_KEYS
            text = path.read_text()
            data = tomllib.loads(text)
            keep = {k: v for k, v in data.get("controller", {}).items() if k not in DERIVED_KEYS}
            lines, skip = [], False
            for line in text.splitlines():
                if line.strip().startswith("["):
                    skip = line.strip() == "[controller]"
                if not skip:
                    lines.append(line)
            lines.append("[controller]")
            lines += [f"{k} = {json.dumps(v)}" for k, v in keep.items()]
            path = folder / f"{arm.name}.toml"
            path.write_text("\n".join(lines) + "\n")
        return load_setup(path), None
    root = robots_dir()
    hydro = folder / f"{arm.name}.hydro.toml"
    hydro.write_text(sidecar_text(arm) + extra)
    return load_setup(root / arm.urdf, hydro), hydro


# the seeded joint trajectory: WAYPOINTS rest-to-rest segments, each joint moving at most STEP of
# its range (MAX_STEP rad | MAX_STEP_M m) per segment, at most SPEED_SHARE of its speed limit
WAYPOINTS = 4
STEP, MAX_STEP, MAX_STEP_M = 0.25, 0.6, 0.1
SPEED_SHARE = 0.5
SEGMENT = (0.5, 1.0)     # s, the shortest and the longest segment
OPEN_RANGE = (-math.pi, math.pi)      # rad | (-0.2, 0.2) m: a joint without position limits
EDGE = 0.1               # keep this share of the range away from each limit


def seed_of(name: str) -> int:
    return int(hashlib.sha256(name.encode()).hexdigest()[:8], 16)


def trajectory_text(setup, seed: int) -> str:
    """A joint trajectory (TOML) inside the setup's position and speed limits, drawn with ``seed``."""
    rng = np.random.default_rng(seed)
    n = setup.arm.n
    prismatic = np.array([l.joint == "prismatic" for l in setup.arm.links])
    limits = setup.limits or [None] * n
    lo = np.array([l.lower if l is not None and math.isfinite(l.lower) else (-0.2 if p else OPEN_RANGE[0])
                   for l, p in zip(limits, prismatic)])
    hi = np.array([l.upper if l is not None and math.isfinite(l.upper) else (0.2 if p else OPEN_RANGE[1])
                   for l, p in zip(limits, prismatic)])
    speed = np.array([l.velocity if l is not None and math.isfinite(l.velocity) else math.inf for l in limits])
    span = hi - lo
    inner_lo, inner_hi = lo + EDGE * span, hi - EDGE * span
    # a quintic rest-to-rest segment peaks at 1.875 dq / h; central-difference knot speeds add up to 2x
    peak = 2 * 1.875
    step = np.minimum.reduce([STEP * span, np.where(prismatic, MAX_STEP_M, MAX_STEP),
                              SPEED_SHARE * speed * SEGMENT[1] / peak])
    q = [np.clip(0.5 * (lo + hi) + rng.uniform(-0.25, 0.25, n) * span, inner_lo, inner_hi)]
    for _ in range(WAYPOINTS - 1):
        q.append(np.clip(q[-1] + rng.uniform(-1.0, 1.0, n) * step, inner_lo, inner_hi))
    q = np.array(q)
    h = max(SEGMENT[0], float(np.max(peak * np.abs(np.diff(q, axis=0)) / (SPEED_SHARE * speed))))
    h = math.ceil(h * 10) / 10
    rows = [[round(k * h, 6), *(round(float(v), 6) for v in q[k])] for k in range(WAYPOINTS)]
    return 'kind = "joint"\nwaypoints = [' + ",\n             ".join(json.dumps(r) for r in rows) + "]\n"


def four_runs(setup, ref) -> dict:
    """The paper's four runs in the Python loop: max / median mm and the observer-bound share."""
    from codegen.simulation.closed_loop import RUNS, LoopFunctions, simulate, warning_counts
    from codegen.simulation.compare import error_stats
    fns = LoopFunctions.of(setup)
    out = {}
    for run in RUNS:
        log = simulate(setup, ref, run, fns)
        stats = error_stats(log, setup.scenario.settle)
        finite = bool(np.isfinite(log).all())
        out[run.name] = {"max_mm": float(stats["max_mm"]) if finite else None,
                         "median_mm": float(stats["median_mm"]) if finite else None,
                         "observer_bound_share": warning_counts(setup, log, run, 0.0)["observer_bound"]["share"]}
    return out


def measure(arm: ZooArm, folder: Path, variant: Variant = Variant()) -> dict:
    """One arm: load, trajectory, derived settings, the four runs (or the refusal's message)."""
    from codegen.model import settings_rules
    from codegen.simulation.derived import derive_for
    from codegen.simulation.trajectory import reference
    t0 = time.time()
    zeta_min = getattr(settings_rules, "ZETA_MIN", None)     # an earlier checkout may not have it
    if variant.zeta_min is not None:
        settings_rules.ZETA_MIN = variant.zeta_min
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            setup, hydro = load(arm, folder, variant.sidecar)
            move = folder / f"{arm.name}_move.toml"
            move.write_text(trajectory_text(setup, seed_of(arm.name + variant.seed)))
            setup = derive_for(setup, move, limits=True)
    except Exception as exc:        # an arm the code refuses: recorded with its message
        return {"refused": str(exc).splitlines()[-1][:400]}
    finally:
        if zeta_min is not None:
            settings_rules.ZETA_MIN = zeta_min
    ref = reference(setup, move)
    runs = four_runs(setup, ref)
    return {"joints": setup.arm.n, "derived": setup.derived_controller, "runs": runs,
            "duration_s": float(ref.t[-1]), "seconds": round(time.time() - t0, 1),
            "criteria": criteria(runs)}


def criteria(runs: dict) -> dict:
    """The test's three criteria on the max error (None where a run diverged)."""
    m = {k: runs[k]["max_mm"] for k in RUN_NAMES}
    if any(v is None for v in m.values()):
        return {"observers_within_10pc": False, "extended_not_worse_than_sacd": False, "extended_3x_better_than_pid": False}
    return {"observers_within_10pc": m["sacd_observer"] <= OBSERVER_SLACK * m["sacd"],
            "extended_not_worse_than_sacd": m["extended_observer"] <= m["sacd"],
            "extended_3x_better_than_pid": m["extended_observer"] * EXTENDED_GAIN <= m["pid"]}


def tuned(arm: ZooArm, folder: Path, trials: int, runs: int) -> dict:
    """``python -m codegen tune`` on the arm (its sidecar and trajectory), then the four runs with
    the tuned settings: what tuning reaches where the derived defaults fall short."""
    import subprocess
    import tomllib
    from codegen.simulation.derived import derive_for
    from codegen.simulation.trajectory import reference
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        setup, hydro = load(arm, folder)
    move = folder / f"{arm.name}_move.toml"
    move.write_text(trajectory_text(setup, seed_of(arm.name)))
    source = [str(REPO / arm.arm_file if not arm.strip_controller else folder / f"{arm.name}.toml")] if arm.arm_file \
        else [str(robots_dir() / arm.urdf), "--hydro", str(hydro)]
    out = folder / f"{arm.name}_tune"
    t0 = time.time()
    proc = subprocess.run([sys.executable, "-m", "codegen", "tune", *source, "--trajectory", str(move), "--trials",
                           str(trials), "--runs", str(runs), "--workers", "1", "--out", str(out)],
                          capture_output=True, text=True, cwd=folder)
    if proc.returncode != 0:
        return {"failed": (proc.stderr or proc.stdout).strip().splitlines()[-1][:400]}
    summary = json.loads((out / "tuning.json").read_text())
    section = tomllib.loads((out / "tuned.toml").read_text())["controller"]
    keys = "".join(f"{k} = {v!r}\n" for k, v in section.items())
    text = Path(source[-1]).read_text()             # the sidecar, or the arm file
    # a stripped arm file ends with its [controller] section; the others get one
    text += keys if arm.strip_controller else "[controller]\n" + keys
    tuned_file = folder / f"{arm.name}_tuned.toml"
    tuned_file.write_text(text)
    from codegen.description.load import load_setup
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        setup = load_setup(robots_dir() / arm.urdf, tuned_file) if hydro else load_setup(tuned_file)
        setup = derive_for(setup, move, limits=True)
    return {"trials": trials, "draws": runs, "objective_mm": _objectives(summary), "tuned": summary["tuned"],
            "runs": four_runs(setup, reference(setup, move)), "seconds": round(time.time() - t0)}


def _objectives(summary: dict) -> dict:
    return {name: summary[f"{name}_objective_mm"] for name in ("baseline", "tuned")}


def merge(path: Path, label: str, results: dict, tunes: dict) -> dict:
    data = json.loads(path.read_text()) if path.is_file() else {}
    data.setdefault("command", "python bench/zoo.py --label LABEL [--tune ...]  (before: PYTHONPATH at main 50c057f)")
    data.setdefault("criteria", {"observers": f"SACD + observers <= {OBSERVER_SLACK} x SACD",
                                 "extended": f"extended + observers <= SACD and <= PID / {EXTENDED_GAIN}"})
    data["arms"] = [a.name for a in ARMS if a.name in data.get("arms", []) or a.name in results or a.name in tunes]
    data.setdefault("labels", {}).setdefault(label, {}).update(results)
    if label in VARIANTS and label != "after":
        v = VARIANTS[label]
        data.setdefault("variants", {})[label] = {"seed": v.seed, "sidecar": v.sidecar, "zeta_min": v.zeta_min}
    if tunes:
        data.setdefault("tune", {}).update(tunes)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    return data


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--label", default="after", help="the results' label: after, or a variant's name (VARIANTS), "
                        "or before (PYTHONPATH at an earlier checkout: the main table's arms and trajectories)")
    parser.add_argument("--only", nargs="*", default=None, help="these arms only (names as in ARMS)")
    parser.add_argument("--fast", action="store_true", help="the test's fast subset only")
    parser.add_argument("--tune", nargs="*", default=None,
                        help="run tune on these arms (no names: on those that miss a criterion)")
    parser.add_argument("--trials", type=int, default=30)
    parser.add_argument("--runs", type=int, default=8, help="draws per tune trial")
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    if robots_dir() is None:
        print("bench/zoo.py needs example-robot-data: pip install example-robot-data", file=sys.stderr)
        return 2
    variant = VARIANTS.get(args.label, Variant())
    arms = [a for a in ARMS if (args.only is None or a.name in args.only) and (a.fast or not args.fast)
            and not (variant.sidecar and a.arm_file)]
    results, tunes = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for arm in arms:
            res = measure(arm, folder, variant)
            results[arm.name] = res
            print(f"{arm.name:22s} " + (res["refused"][:150] if "refused" in res else
                  " ".join(f"{res['runs'][k]['max_mm'] or math.nan:8.3g}" for k in RUN_NAMES) + "  bound " +
                  " / ".join(f"{res['runs'][k]['observer_bound_share']:.2f}" for k in ("sacd_observer", "extended_observer"))
                  + f"  criteria {res['criteria']}  ({res['seconds']} s)"), flush=True)
            merge(args.out, args.label, {arm.name: res}, {})
            short = "refused" not in res and not all(res["criteria"].values())
            if args.tune is not None and (arm.name in args.tune or (not args.tune and short)):
                tunes[arm.name] = tuned(arm, folder, args.trials, args.runs)
                print(f"  tune: {tunes[arm.name]}", flush=True)
                merge(args.out, args.label, {}, {arm.name: tunes[arm.name]})
    return 0


if __name__ == "__main__":
    sys.exit(main())
