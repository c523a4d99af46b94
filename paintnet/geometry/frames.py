"""Tool frames along strokes: the roll about the spray axis carried by parallel transport.

A pose fixes only the spray direction ``d``; the roll about it is free (the gun is symmetric).
Choosing each frame independently, e.g. by the minimal rotation from ``e_x`` to ``d``
(:func:`paintnet.geometry.poses.direction_to_rotation`), is ill-conditioned near ``d = −e_x``:
there the roll jumps by up to 180° between neighbouring poses while ``d`` barely moves — a wrist
flip in the middle of a paint pass. Here the first pose of each stroke takes the minimal rotation
and every next frame is the previous one turned by the minimal rotation from ``d_i`` to
``d_{i+1}``, so inside a stroke consecutive frames turn by exactly the angle between their spray
directions (a discrete rotation-minimising frame).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from paintnet.geometry.poses import direction_to_rotation, normalize_directions


def minimal_rotations(d_from: np.ndarray, d_to: np.ndarray) -> np.ndarray:
    """Matrices ``(N, 3, 3)`` of the smallest rotations taking unit ``d_from`` to unit ``d_to``.

    Opposite vectors (a 180° turn, never seen inside a real stroke) turn about an axis
    perpendicular to ``d_from``.
    """
    a = normalize_directions(np.atleast_2d(d_from))
    b = normalize_directions(np.atleast_2d(d_to))
    axis = np.cross(a, b)
    s = np.linalg.norm(axis, axis=1)
    c = np.sum(a * b, axis=1)
    angle = np.arctan2(s, c)
    unit = np.zeros_like(axis)
    ok = s > 1e-12
    unit[ok] = axis[ok] / s[ok, None]
    flip = ~ok & (c < 0)
    if np.any(flip):
        # Any axis perpendicular to a: cross with the basis vector least aligned with it.
        helper = np.eye(3)[np.argmin(np.abs(a[flip]), axis=1)]
        perp = np.cross(a[flip], helper)
        unit[flip] = perp / np.linalg.norm(perp, axis=1, keepdims=True)
    return Rotation.from_rotvec(unit * angle[:, None]).as_matrix().reshape(-1, 3, 3)


def transported_frames(directions: np.ndarray, stroke_index: np.ndarray) -> Rotation:
    """Tool frames ``(N,)`` whose x axis is each direction, roll transported along each stroke.

    ``stroke_index`` ``(N,)`` marks where strokes start (a change of value); the first pose of a
    stroke takes the minimal rotation from ``e_x``, so a stroke's frames do not depend on the
    strokes before it.
    """
    d = normalize_directions(np.atleast_2d(directions))
    si = np.asarray(stroke_index).reshape(-1)
    if len(si) != len(d):
        raise ValueError(f"{len(d)} directions but {len(si)} stroke indices")
    if len(d) == 0:
        return Rotation.identity(0)
    start = np.ones(len(d), dtype=bool)
    start[1:] = si[1:] != si[:-1]
    mats = direction_to_rotation(d).as_matrix().reshape(-1, 3, 3)
    steps = minimal_rotations(d[:-1], d[1:]) if len(d) > 1 else np.zeros((0, 3, 3))
    for i in range(1, len(d)):
        if not start[i]:
            mats[i] = steps[i - 1] @ mats[i - 1]
    # from_matrix re-orthonormalises the rounding drift of long products.
    return Rotation.from_matrix(mats)
