"""Roll for clearance: with an angled gun head, the roll chooses where the gun body goes.

A straight gun's body lies on the spray axis whatever the roll; with a head angle ``A`` the body
leaves the nozzle at ``A`` from the spray axis, on the side the tool x axis points to. For a
pose (nozzle ``p``, spray axis ``d``) and a roll (the unit vector ``r ⟂ d`` along tool x) the
flange sits at ``p + L (sin A · r − cos A · d)`` and the last link runs on to the wrist: both
follow from the pose and the roll alone, without inverse kinematics. So a stroke's candidate
rolls (``count`` around the circle, in a frame parallel-transported along the stroke: one
candidate index is a roll that follows the stroke smoothly) are scored by one batched sphere
query, and a shortest path over (pose, candidate) picks the roll sequence that hits the part
least, stays near the roll the free solve chose (its choice for the joint limits) and turns by
at most one candidate step between neighbouring poses, so roll changes never flip the wrist.
The solver then follows that roll (:func:`paintnet.robot.ik.solve_ik`, ``roll_ref``) and the
full check decides (:mod:`paintnet.robot.solve`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from paintnet.geometry.frames import transported_frames
from paintnet.robot.collide import capsule_spheres


def roll_basis(directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors ``(N, 3)`` ⟂ each spray direction, transported along one stroke."""
    m = transported_frames(directions, np.zeros(len(directions), dtype=np.int64)).as_matrix()
    m = m.reshape(-1, 3, 3)
    return m[:, :, 1], m[:, :, 2]


def candidate_rolls(e1: np.ndarray, e2: np.ndarray, count: int) -> np.ndarray:
    """``(N, K, 3)`` tool x axes at ``count`` rolls ``2πk/K`` from ``e1`` towards ``e2``."""
    phi = 2.0 * math.pi * np.arange(count) / count
    return np.cos(phi)[None, :, None] * e1[:, None] + np.sin(phi)[None, :, None] * e2[:, None]


def roll_angles(x_axes: np.ndarray, e1: np.ndarray, e2: np.ndarray) -> np.ndarray:
    """``(N,)`` roll (rad) of tool x axes in the basis ``e1, e2`` (NaN rows stay NaN)."""
    return np.arctan2(np.sum(x_axes * e2, axis=1), np.sum(x_axes * e1, axis=1))


def tool_line(
    nozzle: np.ndarray,
    directions: np.ndarray,
    rolls: np.ndarray,
    length_mm: float,
    angle_deg: float,
    wrist_in_flange_mm: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Flange and wrist (the last joint's origin) ``(N, K, 3)`` for nozzles ``(N, 3)``, spray
    axes ``(N, 3)`` and tool x axes ``rolls`` ``(N, K, 3)`` — forward kinematics of the tool
    alone (:meth:`paintnet.robot.model.Gun.tcp_in_flange` inverted)."""
    a = math.radians(angle_deg)
    d = np.broadcast_to(directions[:, None, :], rolls.shape)
    body = math.sin(a) * rolls - math.cos(a) * d  # nozzle → flange
    flange = nozzle[:, None, :] + length_mm * body
    # Flange axes: the tool frame [r, d × r, d] times Ry(A)ᵀ.
    fx = math.cos(a) * rolls + math.sin(a) * d
    fy = np.cross(d, rolls)
    w = np.asarray(wrist_in_flange_mm, float)
    wrist = flange + w[0] * fx + w[1] * fy - w[2] * body
    return flange, wrist


def tool_line_hits(
    collider: Any,
    nozzle: np.ndarray,
    directions: np.ndarray,
    rolls: np.ndarray,
    length_mm: float,
    angle_deg: float,
    gun_radius_mm: float,
    wrist_in_flange_mm: np.ndarray,
    wrist_radius_mm: float,
) -> np.ndarray:
    """``(N, K)`` bool: the gun body (nozzle → flange) or the last link (flange → wrist) meets
    the part at each candidate roll. All in the part frame (mm)."""
    n, k = rolls.shape[:2]
    flange, wrist = tool_line(nozzle, directions, rolls, length_mm, angle_deg, wrist_in_flange_mm)
    starts = np.stack([np.broadcast_to(nozzle[:, None, :], rolls.shape), flange], axis=2)
    ends = np.stack([flange, wrist], axis=2)
    radii = np.array([gun_radius_mm, wrist_radius_mm])
    # A zero-radius capsule touches nothing (and would need infinitely many spheres).
    keep = (np.linalg.norm(ends - starts, axis=3).reshape(-1, 2).max(axis=0) > 1e-6) & (radii > 0)
    if not keep.any():
        return np.zeros((n, k), dtype=bool)
    centres, rad, _ = capsule_spheres(
        starts.reshape(n * k, 2, 3)[:, keep], ends.reshape(n * k, 2, 3)[:, keep], radii[keep]
    )
    dist = collider.surface_distance(centres.reshape(-1, 3)).reshape(n * k, -1)
    return np.any(dist < rad[None, :], axis=1).reshape(n, k)


def choose_rolls(
    hits: np.ndarray,
    preferred: np.ndarray | None = None,
    away_cost: float = 0.05,
    step_cost: float = 0.1,
) -> np.ndarray:
    """``(N,)`` candidate index per pose: the sequence with the fewest hits, moving at most one
    candidate between neighbours (cyclic), near ``preferred`` (rad, NaN: no preference).

    Costs per pose: 1 per hit, ``away_cost`` × (angle from the preferred roll) / π, and
    ``step_cost`` per candidate step (so the roll does not wander).
    """
    n, k = hits.shape
    cost = hits.astype(float)
    if preferred is not None:
        phi = 2.0 * math.pi * np.arange(k) / k
        diff = np.abs((phi[None, :] - preferred[:, None] + math.pi) % (2 * math.pi) - math.pi)
        cost += away_cost * np.nan_to_num(diff / math.pi, nan=0.0)
    total = cost[0].copy()
    back = np.zeros((n, k), dtype=np.int64)
    moves = (-1, 0, 1) if k > 2 else (0,)
    for i in range(1, n):
        options = np.stack([np.roll(total, -m) + step_cost * abs(m) for m in moves])
        pick = np.argmin(options, axis=0)
        back[i] = (np.arange(k) + np.array(moves)[pick]) % k
        total = options[pick, np.arange(k)] + cost[i]
    out = np.zeros(n, dtype=np.int64)
    out[-1] = int(np.argmin(total))
    for i in range(n - 1, 0, -1):
        out[i - 1] = back[i, out[i]]
    return out
