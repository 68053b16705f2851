"""Denavit-Hartenberg conventions: standard files converted to the modified (Craig) DH used inside.

A standard-DH row i (d_i, a_i, alpha_i, theta_i) places frame i on joint i+1's axis; modified
DH places it on joint i's axis with (alpha_{i-1}, a_{i-1}) before the joint. Link-attached
vectors and tensors given in the standard frame i map to the modified frame i by
``TransX(a_i) RotX(alpha_i)``.
"""
from __future__ import annotations

import math

import numpy as np


def exact(x: float) -> float:
    """cos/sin of a multiple of pi/2 as exact 0/+-1 (6e-17 is not 0 to the symbolic model)."""
    r = round(x)
    return float(r) if abs(x - r) < 1e-15 else x


def rot_x4(alpha: float) -> np.ndarray:
    c, s = exact(math.cos(alpha)), exact(math.sin(alpha))
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def trans_x(a: float) -> np.ndarray:
    m = np.eye(4)
    m[0, 3] = a
    return m


def standard_to_modified(rows: list[dict]) -> list[np.ndarray]:
    """Per link, the homogeneous map from standard frame i to modified frame i."""
    return [trans_x(row["a"]) @ rot_x4(row["alpha"]) for row in rows]


def modified_offsets(rows: list[dict], i: int, convention: str) -> tuple[float, float]:
    """(alpha_{i-1}, a_{i-1}) of joint i in modified DH."""
    if convention == "modified":
        return rows[i]["alpha"], rows[i]["a"]
    return (rows[i - 1]["alpha"], rows[i - 1]["a"]) if i > 0 else (0.0, 0.0)


def rot_z(theta: float) -> np.ndarray:
    c, s = exact(math.cos(theta)), exact(math.sin(theta))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def placement(joint: str, alpha: float, a: float, d: float, theta: float):
    """Modified-DH row -> (rotation R, translation p, joint offset) of the joint's placement:
    T = TransX(a) RotX(alpha) RotZ(theta) TransZ(d). Revolute: the joint turns theta = q + theta_0
    about z, so R = RotX(alpha) and p = (a, 0, 0) + R (0, 0, d); prismatic: it slides d = q + d_0
    along z, so R = RotX(alpha) RotZ(theta) and p = (a, 0, 0)."""
    r = rot_x4(alpha)[:3, :3]
    if joint == "revolute":
        return r, np.array([a, 0.0, 0.0]) + r @ np.array([0.0, 0.0, d]), theta
    return r @ rot_z(theta), np.array([a, 0.0, 0.0]), d
