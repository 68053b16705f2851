"""The campaign spec (TOML) and the parameter draws it describes.

A spec names the controller modes, the scenario (an optional trajectory file and a shortened
duration), the campaign seed and sampling, and one distribution per parameter. Only parameters
the C harness reads at run time can be swept: the scenario file's fields (``PARAMETERS``), the
plant's true coefficients (``plant.<entry>`` for every fluid and drive entry of
``description.parameters``, absolute values, and the factors ``plant.fluid_scale``,
``plant.drag_scale``, ``plant.added_mass_scale`` on the file's values) and the controller's settings
(``controller.k_p`` ...). A campaign that sweeps ``plant.*`` generates its plant with every fluid and
drive coefficient as a runtime input, one that sweeps ``controller.*`` its controller with those
settings as runtime inputs (``spec_setup``): one build serves every draw. Link masses and the
friction speed stay baked. Every number must be finite, and each distribution's reach is checked
from its arguments against the bounds (a normal between its quantiles NORMAL_EDGE and
1 - NORMAL_EDGE, then its clip): whether a spec is accepted does not depend on the number of runs,
and every error comes before a cluster starts.

Draws are reproducible whatever runs them: Latin hypercube strata are computed over the whole
campaign from the campaign seed, plain random draws from ``default_rng([seed, draw])``, and each
draw's fault seed from ``default_rng([seed, draw, 1])`` - nothing depends on batching or workers.

A late command (``jitter``) is integrated as one plant step with the period's mean voltage
(``jitter_step = "mean"``: half the plant steps of a jittered run) or as ``run`` does by default, the
late part and the rest as two steps (``"split"``): the spec's ``[scenario] jitter_step``, else the arm
file's, else ``JITTER_STEP`` (``Spec.step_for``); the two differ by at most ``JITTER_MEAN_TOL_MM`` in a
run's max error (tests/test_jitter_step.py).
"""
from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, replace
from pathlib import Path
from statistics import NormalDist

import numpy as np

from ..description import parameters as rt
from ..description.schema import ArmFileError, Table, read_toml
from ..description.settings import JITTER_STEPS, Setup
from ..paths import UsageError
from ..simulation.closed_loop import RUNS, Run
from ..simulation.faults import Faults
from ..simulation.scenario_fields import COEFFICIENT_HI, FIELDS, REAL
from ..simulation.trajectory import load_trajectory

SEED_STREAM = 1          # default_rng([seed, draw, SEED_STREAM]): the harness's fault PRNG seed per draw
LHS_STREAM = 2 ** 32     # default_rng([seed, LHS_STREAM]): the Latin hypercube's permutations and jitters
MAX_FAULT_SEED = 2 ** 53  # the harness reads the seed as a double: integers up to 2^53 are exact
NORMAL_EDGE = 1e-12       # quantiles of the normal clipped to (edge, 1 - edge): no infinite draw
MAX_DRAWS = 100_000       # draws per campaign: the client's plan of 1e5 draws x 4 modes takes ~6 s and 0.5 GB
JITTER_STEP = "mean"      # campaigns' and tuning's jitter_step where neither the spec nor the arm file gives one
JITTER_MEAN_TOL_MM = 0.05  # mm: a run's max error, jitter_step "mean" against "split" (measured at most
                           # 0.034 on 400 runs of the built-in arm's robustness spec, docs/campaigns.md)


@dataclass(frozen=True)
class Parameter:
    """A harness scenario field a campaign can sweep."""
    unit: str
    lo: float                # bounds the harness accepts (simulation.scenario_fields), inclusive
    hi: float
    integer: bool
    what: str


# the harness's scenario fields a campaign may draw, with the bounds and units of the field table
PARAMETERS = {f.name: Parameter(f.unit, f.lo, f.hi, f.kind != REAL, f.doc) for f in FIELDS if f.sweep}
SCALES = {"plant.fluid_scale": "drag coefficients, added masses and inertias x this (default the scenario's "
                                   "plant_fluid_scale)",
          "plant.drag_scale": "drag coefficients x this (on top of fluid_scale)",
          "plant.added_mass_scale": "added masses and inertias x this (on top of fluid_scale)"}
NOT_RUNTIME = ("plant_fluid_scale", "fluid_scale", "fluid", "drag", "added_mass", "cd_transverse", "cd_axial",
               "density", "mass", "friction_speed")


def parameter(name: str) -> Parameter | None:
    """What a spec may sweep: a harness field, a plant coefficient (plant.<entry>), a factor
    (plant.*_scale) or a controller setting (controller.<field>); None for anything else."""
    if name in PARAMETERS:
        return PARAMETERS[name]
    if name in SCALES:
        return Parameter("-", 0.0, 1e3, False, SCALES[name])
    target = name.removeprefix("plant.") if name.startswith("plant.") else name
    try:
        kind, _, field = rt.parse(target)
    except ValueError:
        return None
    if (kind == "controller") == name.startswith("plant.") or field not in rt.UNITS:
        return None
    return Parameter(rt.UNITS[field], 0.0, COEFFICIENT_HI, False, f"the {'plant' if kind != 'controller' else ''}"
                     f"{' ' if kind != 'controller' else ''}{target}")


def model_names(setup: Setup) -> list[str]:
    """The plant.* and controller.* parameters this arm has."""
    fluid = setup.arm.has_fluid
    names = ["plant." + n for n in rt.all_names(setup.arm.n, fluid, controller=False)]
    names += list(SCALES) if fluid else []
    return names + [f"controller.{f}" for f in rt.CONTROLLER_FIELDS]


def spec_setup(setup: Setup, names, jitter_step: str | None = None) -> Setup:
    """The setup a campaign that sweeps the parameters ``names`` builds: the plant's coefficients
    runtime when it sweeps plant.*, the controller's settings runtime when it sweeps controller.*;
    with ``jitter_step`` (``Spec.step_for``; None: the setup's as it is)."""
    if jitter_step is not None:
        setup = replace(setup, scenario=replace(setup.scenario, jitter_step=jitter_step))
    if any(n.startswith("plant.") for n in names):
        setup = rt.with_plant_runtime(setup)
    fields = [n.removeprefix("controller.") for n in names if n.startswith("controller.")]
    return rt.with_controller_runtime(setup, fields) if fields else setup


def runtime_values(setup: Setup, row: dict) -> tuple[list[float], list[float]]:
    """The controller's p and the plant's p of one run (``setup`` as ``spec_setup`` made it):
    defaults, the plant's fluid entries x plant.fluid_scale (instead of the scenario's
    plant_fluid_scale) x plant.drag_scale or plant.added_mass_scale, then absolute plant.<entry>
    and controller.<field> values."""
    p = [float(row.get(e.name, e.nominal)) for e in rt.entries(setup.arm, setup.controller)]
    fluid = float(row.get("plant.fluid_scale", setup.scenario.plant_fluid_scale))
    drag, added = float(row.get("plant.drag_scale", 1.0)), float(row.get("plant.added_mass_scale", 1.0))
    plant = []
    for e in rt.entries(setup.arm, names=[x.name for x in rt.plant_entries(setup)]):     # the file's values
        value = e.nominal
        if e.kind == "link":
            value *= fluid * (drag if e.field in rt.DRAG_FIELDS else added)
        plant.append(float(row.get("plant." + e.name, value)))
    return p, plant
DISTRIBUTIONS = ("uniform", "log-uniform", "normal", "choice", "fixed")
MODE_NAMES = {r.name: r for r in RUNS}


@dataclass(frozen=True)
class Distribution:
    kind: str
    args: tuple               # uniform, log-uniform: (low, high); normal: (mean, std, low, high); choice: values

    def value(self, u: float) -> float:
        """The quantile ``u`` in [0, 1) of this distribution (Latin hypercube and random draws alike)."""
        k, a = self.kind, self.args
        if k == "uniform":       # clamped: rounding never takes a draw past the bounds the spec checked
            return min(a[0] + u * (a[1] - a[0]), a[1])
        if k == "log-uniform":
            return min(max(math.exp(math.log(a[0]) + u * (math.log(a[1]) - math.log(a[0]))), a[0]), a[1])
        if k == "normal":
            x = NormalDist(a[0], a[1]).inv_cdf(min(max(u, NORMAL_EDGE), 1.0 - NORMAL_EDGE))
            return min(max(x, a[2]), a[3])
        if k == "choice":
            return a[min(int(u * len(a)), len(a) - 1)]
        return a[0]


@dataclass(frozen=True)
class Spec:
    path: Path
    text: str                 # the file as given (kept with the results: replay and resume read it)
    seed: int
    runs: int                 # parameter draws; each runs in every mode
    sampling: str             # "latin" or "random"
    modes: tuple[Run, ...]
    batch: int                # closed-loop runs per Dask task
    failure_mm: float         # a run fails when its max error exceeds this (or is not finite)
    duration: float | None    # s, the reference is cut after this time (None: the whole scenario)
    trajectory: Path | None
    params: dict              # name -> Distribution, sorted by name
    map_axes: tuple[str, str] | None
    jitter_step: str | None = None   # [scenario] jitter_step (description.settings.JITTER_STEPS); None: not given

    def step_for(self, setup: Setup) -> str:
        """The jitter step this campaign runs on ``setup``'s arm: the spec's, the arm file's, JITTER_STEP."""
        return self.jitter_step or setup.scenario.jitter_step or JITTER_STEP

    def digest(self) -> str:
        """What makes two campaigns' runs the same (resume checks it): seed, draws, sampling, modes,
        duration, the trajectory file's content and the distributions; not batch, failure_mm or plot."""
        trajectory = hashlib.sha256(self.trajectory.read_bytes()).hexdigest() if self.trajectory else ""
        what = [self.seed, self.runs, self.sampling, [r.name for r in self.modes], self.duration, trajectory,
                {name: [d.kind, list(d.args)] for name, d in self.params.items()}]
        return hashlib.sha256(json.dumps(what).encode()).hexdigest()


def _distribution(t: Table, name: str, value) -> Distribution | None:
    """The distribution of ``param.<name>``, its bounds checked from its arguments (not from draws)."""
    field = t.field(name)
    p = parameter(name)
    if not isinstance(value, dict):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            t.error(name, "a number (fixed) or a table with dist = " + " | ".join(repr(d) for d in DISTRIBUTIONS),
                    value)
            return None
        return Distribution("fixed", (t.number(name, lo=p.lo, hi=p.hi, unit=p.unit),))
    d = Table(value, field, t.source, t.errors)
    kind = d.string("dist", choices=DISTRIBUTIONS)
    if kind in ("uniform", "log-uniform"):
        low = d.number("low", lo=p.lo, hi=p.hi, unit=p.unit)
        high = d.number("high", lo=low, hi=p.hi, unit=p.unit)
        if kind == "log-uniform" and low <= 0:
            d.error("low", "a number > 0 for a log-uniform distribution", low)
        args = (low, high)
    elif kind == "normal":
        low = d.number("low", lo=p.lo, hi=p.hi, unit=p.unit) if d.has("low") else -math.inf   # clip; none by
        args = (d.number("mean", unit=p.unit), d.number("std", lo=0.0, lo_open=True, unit=p.unit), low,  # default
                d.number("high", lo=max(low, p.lo), hi=p.hi, unit=p.unit) if d.has("high") else math.inf)
    elif kind == "choice":
        values = d.raw("values", None)
        if not (isinstance(values, list) and values and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and p.lo <= v <= p.hi for v in values)):
            d.error("values", f"a non-empty list of numbers in [{p.lo:g}, {p.hi:g}] [{p.unit}]", values)
            values = [p.lo]
        args = tuple(float(v) for v in values)
    else:
        args = (d.number("value", lo=p.lo, hi=p.hi, unit=p.unit),)
    d.done()
    dist = Distribution(kind, args)
    if kind == "normal":
        _check_reach(t, name, dist)
    return dist


def _check_reach(t: Table, name: str, dist: Distribution) -> None:
    """A normal's draws lie between its quantiles NORMAL_EDGE and 1 - NORMAL_EDGE (then its clip):
    both ends must be values the harness accepts, whatever the number of runs."""
    p = parameter(name)
    lo, hi = dist.value(0.0), dist.value(1.0)
    if not (p.lo <= lo and hi <= p.hi):
        t.error(name, f"a normal within [{p.lo:g}, {p.hi:g}] {p.unit}: with mean {dist.args[0]:g} and std "
                f"{dist.args[1]:g} its draws reach [{lo:g}, {hi:g}] (quantiles {NORMAL_EDGE:g} to 1 - {NORMAL_EDGE:g}"
                f"), whatever the number of runs: clip it with low and high")


def read_spec(path, setup: Setup, runs: int | None = None) -> Spec:
    """The spec file, every error reported at once (ArmFileError: file, field and fix)."""
    path = Path(path)
    data, raw = read_toml(path, "campaign spec")
    text = raw.decode("utf-8")
    t = Table(data, "", str(path))
    if runs is not None and runs > MAX_DRAWS:
        raise UsageError(f"--runs {runs}: at most {MAX_DRAWS} draws per campaign: split it into campaigns of "
                         f"other seeds")
    seed = t.integer("seed", lo=0, hi=2 ** 63 - 1)       # numpy's default_rng takes any such integer
    n = runs if runs is not None else t.integer("runs", lo=1, hi=2 ** 63)    # bounded by MAX_DRAWS below
    if runs is not None:
        t.has("runs")
    elif n > MAX_DRAWS:
        n = t.error("runs", f"an integer in [1, {MAX_DRAWS}] (draws per campaign: split a larger one into "
                    f"campaigns of other seeds)", n, 1)
    sampling = t.string("sampling", "latin", choices=("latin", "random"))
    mode_names = t.raw("modes", ["extended_observer"])
    if not (isinstance(mode_names, list) and mode_names
            and all(isinstance(m, str) and m in MODE_NAMES for m in mode_names)
            and len(set(mode_names)) == len(mode_names)):
        t.error("modes", "a list of distinct controller modes from " + ", ".join(MODE_NAMES), mode_names)
        mode_names = ["extended_observer"]
    batch = t.integer("batch", 20, lo=1)
    failure_mm = t.number("failure_mm", 10.0, lo=0.0, lo_open=True, unit="mm")
    s = t.table("scenario", {})
    duration = (s.number("duration", lo=setup.scenario.settle, lo_open=True, unit="s")
                if s.has("duration") else None)
    trajectory = s.string("trajectory", None) if s.has("trajectory") else None
    jitter_step = s.string("jitter_step", choices=JITTER_STEPS) if s.has("jitter_step") else None
    if trajectory is not None and not _is_file(path.parent / trajectory):
        trajectory = s.error("trajectory", f"a trajectory file (relative to the spec's folder {path.parent})",
                             trajectory)
    elif trajectory is None and setup.arm.n != 3:
        s.error("trajectory", f"a trajectory file for the {setup.arm.n}-joint arm {setup.arm.name} (the paper's "
                f"path needs three joints)")
    s.done()
    ptable = t.table("param", {})
    params = {}
    known = model_names(setup)
    for name in sorted(ptable.data):
        ptable.used.add(name)
        if name not in PARAMETERS and name not in known:
            why = (" (a plant's fluid coefficient is plant.<entry>, e.g. plant.link[0].fluid.cd_transverse, or a "
                   "factor plant.fluid_scale; link masses and the friction speed are baked into the generated "
                   "plant_step: change them in the arm file and generate again)"
                   if any(name.startswith(w) or w in name for w in NOT_RUNTIME) else "")
            ptable.error(name, "a parameter the C harness reads at run time" + why + "; supported: "
                         + ", ".join(PARAMETERS) + ", plant.fluid_scale, plant.drag_scale, plant.added_mass_scale, "
                         f"plant.<entry> ({known[0] if known else ''} ...), controller.<"
                         + "|".join(rt.CONTROLLER_FIELDS) + ">")
            continue
        dist = _distribution(ptable, name, ptable.data[name])
        if dist is not None:
            params[name] = dist
    plot = t.table("plot", {})
    axes = plot.raw("map", None)
    if axes is not None and not (isinstance(axes, list) and len(axes) == 2
                                 and all(isinstance(a, str) and a in params for a in axes)
                                 and axes[0] != axes[1]):
        plot.error("map", "two different swept parameters of [param] (" + ", ".join(params) + ")", axes)
        axes = None
    plot.done()
    t.done()
    t.check()
    traj = (path.parent / trajectory).resolve() if trajectory else None
    if traj is not None:
        load_trajectory(traj, setup)      # TrajectoryError: before a cluster starts or --out is made
    return Spec(path, text, seed, n, sampling, tuple(MODE_NAMES[m] for m in mode_names), batch, failure_mm,
                duration, traj, params, tuple(axes) if axes else None, jitter_step)


def _is_file(path: Path) -> bool:
    try:
        return path.is_file()
    except OSError:                       # a name too long for the file system
        return False


def quantiles(spec: Spec) -> np.ndarray:
    """(runs, parameters) quantiles in [0, 1): Latin hypercube strata over the whole campaign, or
    independent uniforms per draw."""
    n, p = spec.runs, len(spec.params)
    if spec.sampling == "random":
        return np.array([np.random.default_rng([spec.seed, i]).random(p) for i in range(n)]).reshape(n, p)
    rng = np.random.default_rng([spec.seed, LHS_STREAM])
    u = np.empty((n, p))
    for j in range(p):
        u[:, j] = (rng.permutation(n) + rng.random(n)) / n
    return u


def draws(spec: Spec) -> dict[str, np.ndarray]:
    """Every parameter's value per draw, and each draw's fault seed (``seed``)."""
    u = quantiles(spec)
    out = {}
    for j, (name, dist) in enumerate(spec.params.items()):
        values = np.array([dist.value(x) for x in u[:, j]])
        out[name] = np.rint(values) if parameter(name).integer else values
    out["seed"] = np.array([int(np.random.default_rng([spec.seed, i, SEED_STREAM]).integers(1, MAX_FAULT_SEED))
                            for i in range(spec.runs)], dtype=np.int64)
    return out


def scenario_values(setup: Setup, row: dict) -> tuple[Setup, Faults]:
    """The setup (friction step of the arm file's scenario, replaced where swept) and the Faults of
    one run's parameters: what the library and ``write_scenario`` are given for the same run."""
    sc = setup.scenario
    sc = replace(sc, friction_step_time=float(row.get("friction_step_time", sc.friction_step_time)),
                 friction_step_scale=float(row.get("friction_step_scale", sc.friction_step_scale)))
    kw = {k: row[k] for k in PARAMETERS if k in row and k not in ("friction_step_time", "friction_step_scale")}
    for k in ("encoder_counts", "stuck_periods"):
        if k in kw:
            kw[k] = int(kw[k])
    return replace(setup, scenario=sc), Faults(seed=int(row["seed"]), **{k: float(v) if not isinstance(v, int) else v
                                                                          for k, v in kw.items()})


def mode_run(name: str) -> Run:
    return MODE_NAMES[name]
