"""Controller and scenario settings: read from the arm file's ``[controller]`` and ``[scenario]``
tables, kept next to the arm (a ``Setup``), not inside it — the arm is the hardware, these are
what the engineer tunes and what the experiment does."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from .model import Arm, Vec3
from .schema import Table

# the settings model.settings_rules derives from the arm when the file gives none
DERIVED_KEYS = ("g_star", "tau_filter", "k_obs", "k_p", "k_i", "k_d")   # voltage_limit: none unless given


@dataclass(frozen=True)
class Controller:
    """Observer (eq. 3), SACD (eq. 6) and PID settings, identical for every drive."""
    control_period: float     # s
    k_obs: float              # 1/s, observer gain k
    g_star: float             # rad/s^2, switching gain g*
    tau_filter: float         # s, first-order low-pass time constant of g* sign(e)
    k_p: float                # V/rad
    k_i: float                # V/(rad s)
    k_d: float                # V s/rad
    pid_angle: str            # "output" (q) or "motor" (i_p q): the angle the PID acts on
    voltage_limit: float      # V, |u| clamp; math.inf for none
    load_from: str            # P*: "reference" (q_d, qd_d, qdd_d), "measured" (q, x2/i_p, qdd_d), or
                              # "table": the reference's, from a table made before the run (controller_law)
    # the [controller] keys the file gave; the others are derived from the arm (model.settings_rules)
    given: frozenset = field(default=frozenset(DERIVED_KEYS), compare=False)
    runtime: tuple[str, ...] = ()   # controller.* entries of the runtime parameter vector p
    # online identification (model.rls): RLS on the arm's runtime fluid / drive entries, fed into p
    adapt: bool = False
    adapt_every: int = 1            # periods between refreshes of the estimate the control law uses
    adapt_forgetting: float = 0.999    # RLS forgetting factor per period (memory Ts / (1 - lambda))
    adapt_noise: float = 0.05       # N m | N, expected sigma of the measured delivered torque
    adapt_filter: float = 0.01      # s, time constant of the filter on both sides of the regression
    adapt_min_speed: float = 5.0    # rad/s at the rotor: a joint's torque is used only above it


# where the controller's load P* comes from (model.drives.controller_step, controller_law)
LOAD_FROM = ("reference", "measured", "table")

# the plant's integrators (model.plant.TABLEAUS; *_frozen: mass matrix once per step)
PLANT_INTEGRATORS = ("rk4", "rk3", "heun", "ralston", "rk4_frozen", "rk3_frozen", "heun_frozen")
# a late command (fault "jitter"): "split" = the late part with the previous voltage and the rest with the
# new one (two plant steps); "mean" = one step of the period with the period's mean voltage
JITTER_STEPS = ("split", "mean")


@dataclass(frozen=True)
class Scenario:
    """The paper's experiment (section 6): plant vs model mismatch and the trajectory."""
    duration: float           # s
    plant_fluid_scale: float  # -, plant drag, added mass, added inertia = scale * model's
    friction_step_time: float  # s
    friction_step_scale: float  # -, k_v and M_fr multiplied by this after the step
    friction_speed: float     # rad/s, plant Coulomb regularisation M_fr tanh(x2 / friction_speed)
    plant_substeps: int       # integrator steps per control period
    path_origin: Vec3         # m, base-frame origin of the path frame
    amplitude: float          # m, y = amplitude sin(wavenumber x) + offset
    wavenumber: float         # rad/m
    offset: float             # m
    height: float             # m, z of the path in the path frame
    x_start: float            # m
    x_end: float              # m
    speed: float              # m/s along the path
    ramp: float               # s, smooth start from rest and stop
    settle: float             # s, errors are reported after this time
    plant_integrator: str = "rk3"   # explicit Runge-Kutta of the plant: PLANT_INTEGRATORS
    jitter_step: str | None = None  # how a late command is integrated: JITTER_STEPS; None (not given):
                                    # "split" for run and faults, the campaign spec's default for campaigns


@dataclass(frozen=True)
class JointLimit:
    """One joint's limits (optional in the arm file, from the URDF's <limit>); inf: none."""
    lower: float = -math.inf     # rad | m
    upper: float = math.inf      # rad | m
    velocity: float = math.inf   # rad/s | m/s, |qd| <= velocity
    effort: float = math.inf     # N m | N, |tau| <= effort


def read_limit(t: Table, base: JointLimit = JointLimit()) -> JointLimit:
    """A ``limit = {lower, upper, velocity, effort}`` table over ``base`` (the URDF's); lower <= upper."""
    def number(key, unit, positive=False):
        if not t.has(key):
            return getattr(base, key)
        return t.number(key, lo=0.0 if positive else None, lo_open=positive, unit=unit)
    lim = JointLimit(lower=number("lower", "rad | m"), upper=number("upper", "rad | m"),
                     velocity=number("velocity", "rad/s | m/s", True), effort=number("effort", "N m | N", True))
    t.done()
    if lim.lower > lim.upper:
        t.error("lower", f"a lower limit <= upper ({lim.upper:g}): swap them", lim.lower)
    return lim


@dataclass(frozen=True)
class Setup:
    """What one arm file describes: the arm, its controller settings, its reference scenario."""
    arm: Arm
    controller: Controller
    scenario: Scenario
    # URDF arms: link name -> the drag cylinder derived from its collision geometry (geometry.py)
    derived: dict = field(default_factory=dict, compare=False)
    # the [controller] settings derived from the arm (model.settings_rules.derive) and how
    derived_controller: dict = field(default_factory=dict, compare=False)
    # per joint JointLimit (inf where none), or () when the file and the URDF give none
    limits: tuple = ()
    # entries of the plant's own runtime vector (its true coefficients); None: the arm's entries
    plant_runtime: tuple[str, ...] | None = None
    # URDF arms: the chain's link names, link by link (their sidecar tables are [link.NAME]); () for an arm file
    link_names: tuple[str, ...] = field(default=(), compare=False)
    # the [vehicle] section (description.vehicle.Vehicle): None for a fixed base
    vehicle: object = None
    # the [log] table (description.recorded.LogMap): how recorded files map onto the model; None: none
    log: object = None


def limits_of(links_limits: list) -> tuple:
    """Setup.limits from a per-joint list of JointLimit | None: () when none is given."""
    if all(lim is None for lim in links_limits):
        return ()
    return tuple(lim or JointLimit() for lim in links_limits)


def read_controller(t: Table) -> Controller:
    given = frozenset(k for k in DERIVED_KEYS if t.has(k))
    c = Controller(
        control_period=t.number("control_period", 1e-4, lo=0.0, lo_open=True, unit="s"),
        k_obs=t.number("k_obs", 10.0, lo=0.0, unit="1/s"),
        g_star=t.number("g_star", 7000.0, lo=0.0, lo_open=True, unit="rad/s^2"),
        tau_filter=t.number("tau_filter", 5e-3, lo=0.0, lo_open=True, unit="s"),
        k_p=t.number("k_p", 10.0, lo=0.0, unit="V/rad"),
        k_i=t.number("k_i", 0.01, lo=0.0, unit="V/(rad s)"),
        k_d=t.number("k_d", 0.4, lo=0.0, unit="V s/rad"),
        pid_angle=t.string("pid_angle", "output", choices=("output", "motor")),
        voltage_limit=t.number("voltage_limit", math.inf, lo=0.0, lo_open=True, unit="V")
        if t.has("voltage_limit") else math.inf,
        load_from=t.string("load_from", "reference", choices=LOAD_FROM),
        given=given,
        adapt=flag(t, "adapt"),
        adapt_every=t.integer("adapt_every", 1, lo=1, hi=1_000_000),
        adapt_forgetting=t.number("adapt_forgetting", 0.999, lo=0.5, hi=1.0),
        adapt_noise=t.number("adapt_noise", 0.05, lo=0.0, lo_open=True, unit="N m | N"),
        adapt_filter=t.number("adapt_filter", 0.01, lo=0.0, lo_open=True, unit="s"),
        adapt_min_speed=t.number("adapt_min_speed", 5.0, lo=0.0, unit="rad/s"),
    )
    t.done()
    if c.tau_filter < c.control_period:
        t.error("tau_filter", f"a time constant >= controller.control_period ({c.control_period:g} s)",
                c.tau_filter)
    return c


def flag(t: Table, key: str) -> bool:
    """An optional boolean key (false unless given)."""
    value = t.raw(key, False)
    if not isinstance(value, bool):
        return bool(t.error(key, "true or false", value, False))
    return value


def check_adapt(t: Table, c: Controller, runtime: tuple[str, ...]) -> None:
    """``adapt = true`` needs the entries it identifies among the runtime parameters, and a load P*
    computed online (a table made ahead holds fixed coefficients); errors are recorded on ``t``."""
    if not c.adapt:
        return
    if not any(n.startswith(("link[", "drive[")) for n in runtime):
        t.error("adapt", "false, or the entries to identify declared as runtime parameters "
                "([parameters] runtime = [\"drive\", \"link[1].fluid.cd_transverse\", ...]): the estimate is fed "
                "into p", True)
    if c.load_from == "table":
        t.error("adapt", "false with load_from = 'table' (its P* is computed ahead from fixed coefficients): "
                "set load_from = 'reference' or 'measured'", True)


def read_scenario(t: Table) -> Scenario:
    s = Scenario(
        duration=t.number("duration", 2.6, lo=0.0, lo_open=True, unit="s"),
        plant_fluid_scale=t.number("plant_fluid_scale", 1.2, lo=0.0),
        friction_step_time=t.number("friction_step_time", 2.0, lo=0.0, unit="s"),
        friction_step_scale=t.number("friction_step_scale", 1.2, lo=0.0),
        friction_speed=t.number("friction_speed", 1.0, lo=0.0, lo_open=True, unit="rad/s"),
        plant_substeps=t.integer("plant_substeps", 1, lo=1),
        plant_integrator=t.string("plant_integrator", "rk3", choices=PLANT_INTEGRATORS),
        jitter_step=t.string("jitter_step", choices=JITTER_STEPS) if t.has("jitter_step") else None,
        path_origin=t.vector("path_origin", (0.0, 0.0, 0.67183)),
        amplitude=t.number("amplitude", 0.05, unit="m"),
        wavenumber=t.number("wavenumber", 10.0, unit="rad/m"),
        offset=t.number("offset", 0.5, unit="m"),
        height=t.number("height", 0.01, unit="m"),
        x_start=t.number("x_start", -0.6, unit="m"),
        x_end=t.number("x_end", 0.6, unit="m"),
        speed=t.number("speed", 0.6, lo=0.0, lo_open=True, unit="m/s"),
        ramp=t.number("ramp", 0.3, lo=0.0, lo_open=True, unit="s"),
        settle=t.number("settle", 0.3, lo=0.0, unit="s"),
    )
    t.done()
    return s
