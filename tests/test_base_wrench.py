"""The wrench the vehicle applies to the arm at the mount (issue 23): the rigid part against Pinocchio
with a free-flyer root and a massless base body (its rnea's first six entries), the fluid part against
the links' fluid wrenches carried to the mount, summed here independently of the RNEA."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from codegen.description.reader import arm_from_dict
from codegen.model import fluid as fl
from codegen.model.dynamics import base_wrench
from codegen.model.rnea import Base, forward_pass

from arms import default_dict, no_fluid, pinocchio_model, prismatic_dict

WRENCH_TOL = 1e-10      # N and N m, absolute, per component
STATES = 100
ARMS = {"puma3": default_dict, "cartesian4": prismatic_dict}


def random_state(rng, n):
    q, qd, qdd = rng.uniform(-np.pi, np.pi, n), rng.uniform(-2, 2, n), rng.uniform(-5, 5, n)
    return q, qd, qdd, [rng.uniform(-1, 1, 3) for _ in range(4)]


@pytest.mark.filterwarnings("ignore:.*triangle inequality")
@pytest.mark.parametrize("name", ARMS)
def test_rigid_base_wrench_matches_pinocchio_free_flyer(name):
    pin = pytest.importorskip("pinocchio")        # this test only: the fluid and static ones need none
    d = no_fluid(ARMS[name]())
    arm = arm_from_dict(d, name)
    wrench = base_wrench(arm)
    model = pinocchio_model(d, free_flyer=True)
    data = model.createData()
    rng = np.random.default_rng(23)
    worst = 0.0
    for k in range(STATES):
        q, qd, qdd, (v0, w0, dw0, a0) = random_state(rng, arm.n)
        f0, n0 = (np.array(x).ravel() for x in wrench(q, qd, qdd, v0, w0, dw0, a0))
        # free flyer at the identity pose: body-frame velocity (v0, w0); its spatial acceleration's
        # linear part is the classical a0 minus w0 x v0
        q_pin = np.concatenate([np.zeros(3), [0, 0, 0, 1], q])
        v_pin = np.concatenate([v0, w0, qd])
        a_pin = np.concatenate([a0 - np.cross(w0, v0), dw0, qdd])
        ref = pin.rnea(model, data, q_pin, v_pin, a_pin)
        err = np.abs(np.concatenate([f0, n0]) - ref[:6]).max()
        worst = max(worst, err)
        assert err < WRENCH_TOL, f"{name} state {k}: |base wrench - pin.rnea[:6]| = {err:.3e} > {WRENCH_TOL:g}"
    print(f"{name}: worst |base wrench - pinocchio| {worst:.2e}")


def _carried(rot_to_0, origin_0, f, n):
    """A wrench (f, n about a link's origin, link frame) expressed in frame 0 about the mount."""
    f0 = rot_to_0 @ f
    return f0, rot_to_0 @ n + np.cross(origin_0, f0)


@pytest.mark.filterwarnings("ignore:.*triangle inequality")
@pytest.mark.parametrize("name", ARMS)
def test_fluid_part_is_the_sum_of_the_links_fluid_wrenches_at_the_mount(name):
    d = ARMS[name]()
    d.setdefault("fluid", {"density": 1000.0, "viscosity": 1e-3})
    arm, dry = arm_from_dict(d, name), arm_from_dict(no_fluid(d), name)
    assert arm.has_fluid
    wet_f, dry_f = base_wrench(arm), base_wrench(dry)
    syms = [ca.SX.sym(s, arm.n) for s in ("q", "qd", "qdd")] + [ca.SX.sym(s, 3) for s in ("v0", "w0", "dw0", "a0")]
    motions, rots, origins = forward_pass(arm, *syms[:3], Base(*syms[3:]), ca.DM(arm.gravity))
    per_link = []
    for link, m in zip(arm.links, motions):
        f, n = ca.SX.zeros(3), ca.SX.zeros(3)
        for df, dn in (fl.buoyancy_wrench(arm.fluid, link, m.g), fl.added_mass_wrench(arm.fluid, link, m),
                       fl.drag_wrench(arm.fluid, link, arm.drag_method, arm.slices, m.v, m.w)):
            f, n = f + df, n + dn
        per_link.append((f, n))
    pieces = ca.Function("pieces", syms, [x for fn in per_link for x in fn] + rots + origins)
    rng = np.random.default_rng(24)
    for k in range(STATES):
        q, qd, qdd, base = random_state(rng, arm.n)
        out = [np.array(x) for x in pieces(q, qd, qdd, *base)]
        n = arm.n
        fluid_w, rots_v, origins_v = out[:2 * n], out[2 * n:3 * n], out[3 * n:]
        rot_to_0, origin_0 = np.eye(3), np.zeros(3)
        total_f, total_n = np.zeros(3), np.zeros(3)
        for i in range(n):
            origin_0 = origin_0 + rot_to_0 @ origins_v[i].ravel()   # origin i in frame 0
            rot_to_0 = rot_to_0 @ rots_v[i].T                        # frame i -> frame 0
            f0, n0 = _carried(rot_to_0, origin_0, fluid_w[2 * i].ravel(), fluid_w[2 * i + 1].ravel())
            total_f, total_n = total_f + f0, total_n + n0
        wet = np.concatenate([np.array(x).ravel() for x in wet_f(q, qd, qdd, *base)])
        rigid = np.concatenate([np.array(x).ravel() for x in dry_f(q, qd, qdd, *base)])
        err = np.abs(wet - rigid - np.concatenate([total_f, total_n])).max()
        assert err < WRENCH_TOL * max(1.0, np.abs(wet).max()), (
            f"{name} state {k}: fluid part of the base wrench off the links' summed fluid wrenches by {err:.3e}")


def test_static_base_wrench_holds_weight_minus_buoyancy():
    """At rest, the vertical force the vehicle supplies is the arm's weight minus its buoyancy."""
    d = default_dict()
    arm = arm_from_dict(d, "puma3")
    f0, _ = base_wrench(arm)(np.array([0.3, -0.4, 0.9]), *(np.zeros(3),) * 2, *(np.zeros(3),) * 4)
    g = np.array(arm.gravity)
    weight = sum(link.mass for link in arm.links) * g
    buoy = arm.fluid.density * sum(link.volume for link in arm.links) * g
    expected = -(weight - buoy)
    assert np.allclose(np.array(f0).ravel(), expected, atol=1e-9), f"static base force {f0} vs {expected}"
