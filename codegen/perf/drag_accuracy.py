"""Accuracy and cost of the transverse drag integral along one link: the closed form against the
paper's midpoint slices, both against a converged numerical integral.

The reference splits [0, l] where the transverse speed is smallest and where it crosses the
Reynolds switch, and integrates each piece with a 40-point Gauss-Legendre rule on 200 panels: an
independent computation (no antiderivative), converged to ~1e-14 on these cases.
Cases (``CASES``): generic states; the transverse velocity passing through zero inside the link;
tiny rotation (l|b|/|u| down to 1e-12); moderate rotation (l|b|/|u| from 1e-5 to 3, where the
two formulas of the closed form meet); huge rotation (|u| << l|b|); speeds near the switch; tiny
rotation at the switch speed.
"""
from __future__ import annotations

import ctypes
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np
from numpy.polynomial.legendre import leggauss

from ..description.load import default_arm
from ..export.c_emitter import c_function
from ..export.ir import kernel
from ..export.opcount import op_counts
from ..model import fluid as fl
from ..tools import SINGLE_C_FLAGS, STRICT_C_FLAGS

CASES = ("generic", "zero_crossing", "tiny_rotation", "moderate_rotation", "huge_rotation", "near_switch",
         "tiny_rotation_at_switch")
_NODES, _WEIGHTS = leggauss(40)


def reference_moments(u, b, length, v_switch, c_lin, c_quad, panels: int = 200) -> np.ndarray:
    """A_k = int_0^l c(|u + s b|) s^k ds, k = 0..2, by split composite Gauss-Legendre."""
    uu, ub, bb = u @ u, u @ b, b @ b
    cuts = [0.0, length]
    if bb > 0:
        cuts.append(-ub / bb)
        disc = ub * ub - bb * (uu - v_switch ** 2)
        if disc > 0:
            cuts += [(-ub - np.sqrt(disc)) / bb, (-ub + np.sqrt(disc)) / bb]
    cuts = sorted(c for c in cuts if 0.0 <= c <= length)
    a = np.zeros(3)
    for lo, hi in zip(cuts[:-1], cuts[1:]):
        edges = np.linspace(lo, hi, panels + 1)
        mid, half = 0.5 * (edges[1:] + edges[:-1]), 0.5 * (edges[1:] - edges[:-1])
        s = (mid[:, None] + half[:, None] * _NODES[None, :]).ravel()
        wts = (half[:, None] * _WEIGHTS[None, :]).ravel()
        speed = np.sqrt(np.maximum(uu + 2 * s * ub + s * s * bb, 0.0))
        c = np.where(speed <= v_switch, c_lin, c_quad * speed)
        a += [np.sum(wts * c * s ** k) for k in range(3)]
    return a


def moment_function(method: str, length, v_switch, c_lin, c_quad, slices: int = 10) -> ca.Function:
    uu, ub, bb, uw = (ca.SX.sym(s) for s in ("uu", "ub", "bb", "uw"))
    if method == "closed_form":
        out = fl.closed_form_moments(uu, ub, bb, uw, length, v_switch, c_lin, c_quad)
    else:
        out = fl.slice_moments(uu, ub, bb, length, slices, v_switch, c_lin, c_quad)
    return ca.Function(f"drag_{method}_{slices}", [uu, ub, bb, uw], [ca.vertcat(*out)], {"cse": True})


def float_c_moments(f: ca.Function, folder: Path):
    """The single-precision C the emitter writes for a moment function, compiled under the strict
    flags into ``folder`` and loaded back: a callable (uu, ub, bb, uw) -> A_0..A_2 (as doubles)."""
    body = c_function(kernel(f), "float")
    signature = "void moments(const float *i0, const float *i1, const float *i2, const float *i3, float *o0)"
    src = Path(folder) / "moments.c"
    src.write_text(f"#include <math.h>\n{signature};\n{signature} {{\n"
                   + "".join(f"  float {name};\n" for name in body["locals"])
                   + "".join(f"  (void){name};\n" for name in body["unused"])
                   + "".join(f"  {line}\n" for line in body["body"] + body["stores"]) + "}\n")
    lib = Path(folder) / "moments.so"
    cmd = ["gcc", *STRICT_C_FLAGS, *SINGLE_C_FLAGS, "-O2", "-fPIC", "-shared", "-o", str(lib), str(src), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0 or proc.stderr.strip():
        raise RuntimeError(f"{' '.join(cmd)}\n{proc.stderr}")
    dll = ctypes.CDLL(str(lib))

    def call(*scalars):
        out = (ctypes.c_float * 3)()
        dll.moments(*((ctypes.c_float * 1)(x) for x in scalars), out)
        return np.array(out[:], dtype=float)
    return call


def random_state(rng, case: str, length: float, v_switch: float, axis=np.array([0.0, 0.0, 1.0])):
    """(u, b, w) of one link: transverse velocity at its start, b = w x e_L, angular velocity."""
    w = rng.normal(size=3) * 10 ** rng.uniform(-3, 1)
    v = rng.normal(size=3) * 10 ** rng.uniform(-3, 0.5)
    if case == "zero_crossing":
        b = np.cross(w, axis)
        v = -rng.uniform(0, length) * b + rng.normal(size=3) * 1e-4 * np.linalg.norm(b)
    elif case == "tiny_rotation":
        w = w * 10 ** rng.uniform(-12, -2)
    elif case == "moderate_rotation":
        w_t = u_of(rng.normal(size=3), axis)
        rho = 10 ** rng.uniform(-5, 0.5)
        w = w_t / np.linalg.norm(w_t) * rho * np.linalg.norm(u_of(v, axis)) / length + (w @ axis) * axis
    elif case == "huge_rotation":
        v = v * 1e-4
    elif case == "near_switch":
        v = v / np.linalg.norm(v) * v_switch * rng.uniform(0.3, 2)
        w = w / np.linalg.norm(w) * v_switch / length * rng.uniform(0, 3)
    elif case == "tiny_rotation_at_switch":
        v = v / np.linalg.norm(v) * v_switch * rng.uniform(0.9, 1.1)
        w = w * 10 ** rng.uniform(-12, -2)
    u = u_of(v, axis)
    return u, np.cross(w, axis), w


def u_of(v, axis):
    """The transverse part of v."""
    return v - (v @ axis) * axis


def wrench_error(a, ref, u, b, axis=np.array([0.0, 0.0, 1.0])) -> float:
    """|drag force and moment from a - from ref| / |from ref| (moment about the cylinder start)."""
    def wrench(m):
        return np.r_[m[0] * u + m[1] * b, np.cross(axis, m[1] * u + m[2] * b)]
    exact = wrench(ref)
    scale = np.linalg.norm(exact)
    return float(np.linalg.norm(wrench(a) - exact) / scale) if scale > 0 else 0.0


def link_constants(link_index: int = 2):
    """length, v_switch, c_lin, c_quad of a default-arm link (per unit length)."""
    arm = default_arm()
    link, fluid = arm.links[link_index], arm.fluid
    d = 2 * link.radius if fluid.re_length == "diameter" else link.radius
    return (link.length, fl.threshold_speed(fluid, d), link.fluid.k_transverse * fluid.viscosity,
            0.5 * fluid.density * link.fluid.cd_transverse * 2 * link.radius)


def per_link_ops(method: str, slices: int = 10) -> dict:
    """Operations of one link's whole drag wrench (axial, spin and transverse) by kind."""
    arm = default_arm()
    v, w = ca.SX.sym("v", 3), ca.SX.sym("w", 3)
    f, m = fl.drag_wrench(arm.fluid, arm.links[2], method, slices, v, w)
    return op_counts(ca.Function("drag", [v, w], [f, m], {"cse": True}))


def accuracy_table(samples_per_case: int = 300, seed: int = 0) -> list[dict]:
    """One row per method: max and median relative wrench error over every case in double (CasADi)
    and the max in single precision (the emitted float C), and per-link ops."""
    length, v_switch, c_lin, c_quad = link_constants()
    methods = [("closed_form", 0), ("slices", 10), ("slices", 40), ("slices", 200)]
    fns = {m: moment_function(m[0], length, v_switch, c_lin, c_quad, m[1]) for m in methods}
    errors = {m: {c: [] for c in CASES} for m in methods}
    float_errors = {m: [] for m in methods}
    rng = np.random.default_rng(seed)
    with tempfile.TemporaryDirectory() as tmp:
        floats = {}
        for m, f in fns.items():
            (Path(tmp) / f.name()).mkdir()
            floats[m] = float_c_moments(f, Path(tmp) / f.name())
        for case in CASES:
            for _ in range(samples_per_case):
                u, b, w = random_state(rng, case, length, v_switch)
                ref = reference_moments(u, b, length, v_switch, c_lin, c_quad)
                args = (u @ u, u @ b, b @ b, u @ w)
                for m, f in fns.items():
                    errors[m][case].append(wrench_error(np.array(f(*args)).ravel(), ref, u, b))
                    float_errors[m].append(wrench_error(floats[m](*args), ref, u, b))
    rows = []
    for m in methods:
        every = np.concatenate([errors[m][c] for c in CASES])
        ops = per_link_ops(*m)
        rows.append({"method": m[0] if m[0] == "closed_form" else f"slices N={m[1]}",
                     "max_rel_error": float(every.max()), "median_rel_error": float(np.median(every)),
                     "worst_case": max(CASES, key=lambda c: max(errors[m][c])),
                     "max_rel_error_float": float(max(float_errors[m])),
                     "sqrt": ops["sqrt"], "log": ops["log"], "ops": ops["total"]})
    return rows
