"""Operation counts of the inverse dynamics against the classical recursive Newton-Euler figures.

Op-count references (multiplications, additions for an n-joint serial arm, general links):
  Luh, Walker, Paul (1980), recursive Newton-Euler: 150n - 48, 131n - 48;
  Balafoutis, Patel, Misra (1988), the most efficient general recursive Newton-Euler:
  93n - 69, 81n - 66 (as tabulated by Featherstone & Orin, "Robot dynamics: equations and
  algorithms", ICRA 2000).
"""
from __future__ import annotations

import math

import casadi as ca

from ..description.model import Arm, without_fluid
from ..description.reader import setup_from_dict
from ..description.settings import Setup
from ..export.opcount import op_counts
from ..model.rnea import rnea


def lwp_ops(n: int) -> int:
    return (150 * n - 48) + (131 * n - 48)


def balafoutis_ops(n: int) -> int:
    return (93 * n - 69) + (81 * n - 66)


def chain_setup(n: int, slices: int) -> Setup:
    """A generic n-joint revolute chain in water (modified DH, alternating twists), for scaling."""
    twists = (0.0, math.pi / 2, 0.0, -math.pi / 2)
    links = []
    for i in range(n):
        links.append(dict(joint="revolute", alpha=twists[i % 4] if i else 0.0, a=0.3 if i % 2 else 0.05,
                          d=0.1 * (i % 3), theta=0.1 * i, mass=5.0 - 0.5 * i, com=[0.15, 0.01 * i, 0.02],
                          inertia=[0.05, 0.04 + 0.002 * i, 0.03], radius=0.05, length=0.3, axis=[1, 0, 0]))
    return setup_from_dict(dict(name=f"chain{n}", convention="modified", slices=slices, link=links), "<chain>")


def fixed_base_rnea(arm: Arm) -> ca.Function:
    """tau(q, qd, qdd) with the base at rest (what the op-count formulas assume)."""
    q, qd, qdd = (ca.SX.sym(s, arm.n) for s in ("q", "qd", "qdd"))
    return ca.Function("fixed_rnea", [q, qd, qdd], [rnea(arm, q, qd, qdd)], {"cse": True})


def op_count_table(arms: list[Arm]) -> list[dict]:
    rows = []
    for arm in arms:
        rigid = without_fluid(arm)
        c = op_counts(fixed_base_rnea(rigid))
        flops = c["add"] + c["mul"] + c["div"]
        rows.append({"arm": arm.name, "n": arm.n, "rigid_flops": flops, "rigid_ops": c,
                     "underwater_ops": op_counts(fixed_base_rnea(arm)),
                     "luh_walker_paul": lwp_ops(arm.n), "balafoutis": balafoutis_ops(arm.n),
                     "ratio_to_balafoutis": flops / balafoutis_ops(arm.n)})
    return rows
