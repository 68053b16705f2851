"""Runtime parameters: the coefficients a user declares as inputs of the generated code instead of
constants (``[parameters] runtime = [...]`` in the arm file or the URDF sidecar).

The paper's premise is that the water's effect on each link is hard to know in advance, so the
coefficients that carry it can be made run-time inputs: one vector ``p`` whose entries are listed,
in a fixed order, by ``parameters``. Selectors are groups or single entries:

- ``"fluid"``: every link's ``cd_transverse``, ``cd_axial``, ``k_transverse``, ``k_axial``, ``k_spin``
  and the scales ``added_mass_scale``, ``added_inertia_scale`` (factors on the file's tensors: the
  uncertainty of an added-mass tensor is its coefficient, not its orientation; a factor >= 0 keeps the
  tensor positive semi-definite, costs one multiplication and is what identification can fit);
- ``"drive"``: every drive's viscous ``k_v`` and Coulomb ``M_fr`` friction;
- ``"density"``: the fluid's density (buoyancy, quadratic drag, the Reynolds switch speed);
- ``"controller"``: the controller's ``k_obs``, ``g_star``, ``tau_filter``, ``k_p``, ``k_i``, ``k_d``;
- single entries by name: ``"link[1].fluid.cd_transverse"``, ``"link[0].fluid.added_mass"`` (its
  scale), ``"drive[2].k_v"``, ``"fluid.density"``, ``"controller.k_p"``.

Order of ``p``: density, then link by link the fluid fields in the order above, then drive by drive
``k_v``, ``M_fr``, then the controller's: the arm's entries always come first, so the vector of a
function built from the arm alone is a prefix of the controller's.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, replace

from .model import Arm

FLUID_FIELDS = ("cd_transverse", "cd_axial", "k_transverse", "k_axial", "k_spin", "added_mass_scale",
                "added_inertia_scale")
DRAG_FIELDS = FLUID_FIELDS[:5]
ADDED_MASS_FIELDS = FLUID_FIELDS[5:]
DRIVE_FIELDS = ("k_v", "M_fr")
CONTROLLER_FIELDS = ("k_obs", "g_star", "tau_filter", "k_p", "k_i", "k_d")
GROUPS = ("fluid", "drive", "density", "controller")
UNITS = {"cd_transverse": "-", "cd_axial": "-", "k_transverse": "-", "k_axial": "-", "k_spin": "m^2",
         "added_mass_scale": "-", "added_inertia_scale": "-", "k_v": "N m s/rad", "M_fr": "N m",
         "density": "kg/m^3", "k_obs": "1/s", "g_star": "rad/s^2", "tau_filter": "s", "k_p": "V/rad",
         "k_i": "V/(rad s)", "k_d": "V s/rad"}
DOCS = {"added_mass_scale": "factor on the link's added_mass tensor",
        "added_inertia_scale": "factor on the link's added_inertia tensor"}
_NAME = re.compile(r"^(?:link\[(\d+)\]\.fluid\.(\w+)|drive\[(\d+)\]\.(\w+)|fluid\.(density)|controller\.(\w+))$")


@dataclass(frozen=True)
class Entry:
    """One element of the runtime parameter vector p."""
    name: str          # e.g. "link[1].fluid.cd_transverse"
    kind: str          # "link", "drive", "fluid" or "controller"
    index: int         # link / drive index (-1 for fluid and controller)
    field: str         # the field it replaces (a *_scale entry multiplies its tensor)
    unit: str
    nominal: float     # the value from the file (1.0 for a scale)

    @property
    def doc(self) -> str:
        return DOCS.get(self.field, "")


def all_names(n_links: int, fluid: bool, controller: bool = True) -> list[str]:
    """Every entry name an arm of ``n_links`` links may declare, in the order of p."""
    names = ["fluid.density"] if fluid else []
    if fluid:
        names += [f"link[{i}].fluid.{f}" for i in range(n_links) for f in FLUID_FIELDS]
    names += [f"drive[{i}].{f}" for i in range(n_links) for f in DRIVE_FIELDS]
    return names + ([f"controller.{f}" for f in CONTROLLER_FIELDS] if controller else [])


def group_names(group: str, n_links: int) -> list[str]:
    if group == "fluid":
        return [f"link[{i}].fluid.{f}" for i in range(n_links) for f in FLUID_FIELDS]
    if group == "drive":
        return [f"drive[{i}].{f}" for i in range(n_links) for f in DRIVE_FIELDS]
    if group == "density":
        return ["fluid.density"]
    return [f"controller.{f}" for f in CONTROLLER_FIELDS]


def canonical(selector: str) -> str:
    """``link[i].fluid.added_mass`` names its scale entry."""
    if selector.endswith((".added_mass", ".added_inertia")) and selector.startswith("link["):
        return selector + "_scale"
    return selector


def expand(selectors, n_links: int, fluid: bool) -> tuple[tuple[str, ...], list[str]]:
    """Selector strings -> (entry names in the order of p, errors). An error names the selector and
    what is allowed."""
    allowed = all_names(n_links, fluid)
    chosen, errors = set(), []
    for s in selectors:
        if not isinstance(s, str):
            errors.append(f"{s!r} is not a string")
        elif s in GROUPS:
            if s in ("fluid", "density") and not fluid:
                errors.append(f"'{s}': the arm has no fluid (medium 'none' or density 0): remove it")
            else:
                chosen.update(group_names(s, n_links))
        elif canonical(s) in allowed:
            chosen.add(canonical(s))
        else:
            errors.append(f"'{s}' is neither a group ({', '.join(GROUPS)}) nor an entry of this {n_links}-link arm "
                          "(link[i].fluid.<" + "|".join(FLUID_FIELDS[:5]) + "|added_mass|added_inertia>, "
                          "drive[i].<k_v|M_fr>, fluid.density, controller.<" + "|".join(CONTROLLER_FIELDS) + ">)")
    return tuple(n for n in allowed if n in chosen), errors


def parse(name: str) -> tuple[str, int, str]:
    """An entry name -> (kind, index, field)."""
    m = _NAME.match(name)
    if m is None:
        raise ValueError(f"not a parameter entry name: {name!r}")
    if m.group(1) is not None:
        return "link", int(m.group(1)), m.group(2)
    if m.group(3) is not None:
        return "drive", int(m.group(3)), m.group(4)
    if m.group(5) is not None:
        return "fluid", -1, "density"
    return "controller", -1, m.group(6)


def nominal(arm: Arm, controller, kind: str, index: int, field: str) -> float:
    if field.endswith("_scale"):
        return 1.0
    if kind == "link":
        return float(getattr(arm.links[index].fluid, field))
    if kind == "drive":
        return float(getattr(arm.links[index].drive, field))
    if kind == "fluid":
        return float(arm.fluid.density)
    if controller is None:
        raise ValueError(f"{kind}.{field}: a controller entry needs the setup, not the arm alone")
    return float(getattr(controller, field))


def entries(arm: Arm, controller=None, names=None) -> tuple[Entry, ...]:
    """The entries of p (default: the arm's declared ones, and the controller's when ``controller``
    is given), each with its unit and nominal value."""
    if names is None:
        names = arm.runtime + (tuple(controller.runtime) if controller is not None else ())
    out = []
    for name in names:
        kind, index, field = parse(name)
        out.append(Entry(name, kind, index, field, UNITS[field], nominal(arm, controller, kind, index, field)))
    return tuple(out)


def parameters(arm_or_setup) -> tuple[Entry, ...]:
    """The runtime parameter vector p of an arm (its fluid, drive and density entries) or of a
    ``Setup`` (those, then the controller's), in order: name, unit, nominal value."""
    if isinstance(arm_or_setup, Arm):
        return entries(arm_or_setup)
    return entries(arm_or_setup.arm, arm_or_setup.controller)


def read_runtime(t, n_links: int, fluid) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """``[parameters] runtime = [...]`` (a schema.Table) -> (the arm's entry names, the controller's);
    errors are recorded on the table."""
    has_fluid = fluid is not None and fluid.density > 0.0
    selectors = t.raw("runtime", [])
    t.done()
    if not isinstance(selectors, list):
        t.error("runtime", "a list of groups (" + ", ".join(GROUPS) + ") or entry names", selectors)
        return (), ()
    names, errors = expand(selectors, n_links, has_fluid)
    for e in errors:
        t.error("runtime", "groups or entry names; " + e)
    return (tuple(n for n in names if not n.startswith("controller.")),
            tuple(n for n in names if n.startswith("controller.")))


def plant_entries(setup) -> tuple[Entry, ...]:
    """The plant's own runtime vector (its true coefficients): ``setup.plant_runtime`` (default: the
    arm's entries), each with its default true value — a fluid coefficient of a link times
    ``scenario.plant_fluid_scale`` (so that this scale keeps its meaning), anything else nominal."""
    names = setup.arm.runtime if setup.plant_runtime is None else setup.plant_runtime
    scale = setup.scenario.plant_fluid_scale
    return tuple(replace(e, nominal=e.nominal * scale) if e.kind == "link" else e
                 for e in entries(setup.arm, names=names))


def with_plant_runtime(setup, groups=("fluid", "drive", "density")):
    """The setup with every entry of ``groups`` in the plant's runtime vector (the controller's p is
    unchanged): one build of the plant serves every draw of a campaign."""
    names, _ = expand([g for g in groups if g != "density" or setup.arm.has_fluid], setup.arm.n, setup.arm.has_fluid)
    return replace(setup, plant_runtime=names)


def with_controller_runtime(setup, fields=CONTROLLER_FIELDS):
    """The setup with the controller settings ``fields`` as runtime entries controller.<field> of p
    (appended to the arm's): what a tuner changes per trial without regenerating."""
    names = tuple(f"controller.{f}" for f in CONTROLLER_FIELDS if f in fields)
    return replace(setup, controller=replace(setup.controller, runtime=names))


def controller_vector(setup) -> list[float]:
    """The nominal p of a setup's controller functions (empty without runtime entries)."""
    return [e.nominal for e in entries(setup.arm, setup.controller)]


def plant_vector(setup) -> list[float]:
    """The default p of a setup's plant functions (empty without plant entries)."""
    return [e.nominal for e in plant_entries(setup)]
