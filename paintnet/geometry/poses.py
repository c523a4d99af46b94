"""Pose maths: PaintNet Euler angles <-> unit spray directions, tool frames and quaternions.

Conventions ([PaintNet-code] in docs/REFERENCES.md): a PaintNet file stores angles ``A, B, C`` in
degrees and the gun rotation is ``Rotation.from_euler('yzx', [B, C, A])`` with *extrinsic* axes,
i.e. ``R = Rx(A) @ Rz(C) @ Ry(B)``. The spray direction is the tool x axis, ``d = R @ e_x``:

    d = (cosC·cosB,  cosA·sinC·cosB + sinA·sinB,  sinA·sinC·cosB − cosA·sinB)

Going back, a direction has no roll, so the tool frame is the *minimal rotation* taking ``e_x`` to
``d`` (what the authors' exporter uses); a direction exactly opposite to ``e_x`` turns by π about
``e_z``. All functions take any leading batch shape ``(..., 3)``.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.spatial.transform import Rotation

_EPS = 1e-12


def euler_to_direction(a_rad: np.ndarray, b_rad: np.ndarray, c_rad: np.ndarray) -> np.ndarray:
    """Spray directions ``(..., 3)`` from PaintNet angles A, B, C (radians), closed form."""
    a, b, c = np.asarray(a_rad, float), np.asarray(b_rad, float), np.asarray(c_rad, float)
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    return np.stack([cc * cb, ca * sc * cb + sa * sb, sa * sc * cb - ca * sb], axis=-1)


def normalize_directions(d: np.ndarray) -> np.ndarray:
    """Unit vectors along ``d`` (``(..., 3)``); raises on (near-)zero vectors."""
    d = np.asarray(d, dtype=float)
    n = np.linalg.norm(d, axis=-1, keepdims=True)
    if np.any(n < 1e-9):
        raise ValueError("cannot normalise a zero-length direction vector")
    return d / n


def unit_rows(v: np.ndarray) -> np.ndarray:
    """Rows of ``v`` scaled to unit length; (near-)zero rows stay as they are."""
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 1e-12, n, 1.0)


def direction_to_rotation(d: np.ndarray) -> Rotation:
    """Minimal rotations taking ``e_x`` to each unit direction in ``d`` (``(N, 3)``)."""
    d = normalize_directions(np.atleast_2d(d))
    ex = np.array([1.0, 0.0, 0.0])
    axis = np.cross(ex, d)  # (N, 3) = (0, -dz, dy)
    s = np.linalg.norm(axis, axis=-1)
    angle = np.arctan2(s, d[:, 0])
    rotvec = np.zeros_like(d)
    ok = s > _EPS
    rotvec[ok] = axis[ok] / s[ok, None] * angle[ok, None]
    flipped = (~ok) & (d[:, 0] < 0)
    rotvec[flipped] = np.array([0.0, 0.0, np.pi])
    return Rotation.from_rotvec(rotvec)


def direction_to_euler(d: np.ndarray) -> np.ndarray:
    """PaintNet angles ``(N, 3)`` = (A, B, C) in radians whose tool x axis is ``d``."""
    with warnings.catch_warnings():
        # Gimbal lock (d ⟂ x-z plane): the free angle is the unrepresented roll, so any value is right.
        warnings.simplefilter("ignore", UserWarning)
        bca = direction_to_rotation(d).as_euler("yzx")  # columns B, C, A
    return np.stack([bca[:, 2], bca[:, 0], bca[:, 1]], axis=-1)


def euler_to_rotation(abc_rad: np.ndarray) -> Rotation:
    """scipy rotations from PaintNet angles ``(N, 3)`` = (A, B, C) in radians."""
    abc = np.atleast_2d(abc_rad)
    return Rotation.from_euler("yzx", np.stack([abc[:, 1], abc[:, 2], abc[:, 0]], axis=-1))


def direction_to_quaternion_wxyz(d: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(N, 4)``, scalar first, of the tool frame whose x axis is ``d``.

    The sign is fixed so that ``w >= 0``, which makes exported programs deterministic.
    """
    xyzw = direction_to_rotation(d).as_quat()
    q = np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=-1)
    q[q[:, 0] < 0] *= -1.0
    return q


def angle_between(d1: np.ndarray, d2: np.ndarray) -> np.ndarray:
    """Angle in radians between unit vectors (``(..., 3)``), accurate near zero."""
    cross = np.linalg.norm(np.cross(d1, d2), axis=-1)
    dot = np.sum(d1 * d2, axis=-1)
    return np.arctan2(cross, dot)
