"""Preprocessing steps (paper §III; [PaintNet-code] in docs/REFERENCES.md), each a pure function
with explicit, seeded parameters.

Part -> points: dense Poisson-disk surface sampling, then a uniform random subset of
``pc_points``. Program -> training targets: resampling (time-uniform over the whole file as in
PaintNet, or equal-spaced per stroke in the normalised 6-D space as in MaskPlanner), then
normalisation and λ-segments (:mod:`paintnet.data.segments`).
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import trimesh

log = logging.getLogger(__name__)


def sample_surface_dense(
    mesh: trimesh.Trimesh, n_dense: int, seed: int | np.random.Generator
) -> np.ndarray:
    """~``n_dense`` near-evenly spaced surface points ``(n, 3)`` (mm), Poisson-disk style.

    trimesh's ``sample_surface_even`` draws random points and removes those closer than
    ``sqrt(area / (3 n))``; it may return fewer than asked, which the caller tops up. The authors
    used point-cloud-utils, whose dense count depends on its version; a fixed,
    seeded count is the documented choice here.
    """
    import trimesh

    rng = np.random.default_rng(seed)
    pts, _ = trimesh.sample.sample_surface_even(mesh, int(n_dense), seed=rng)
    return np.asarray(pts, dtype=np.float64)


def sample_part_points(
    mesh: trimesh.Trimesh,
    pc_points: int,
    n_dense: int,
    seed: int | np.random.Generator,
) -> np.ndarray:
    """``pc_points`` surface points ``(pc_points, 3)`` in mm: dense Poisson-disk, then a subset."""
    import trimesh

    rng = np.random.default_rng(seed)
    dense = sample_surface_dense(mesh, max(n_dense, pc_points), rng)
    if len(dense) < pc_points:
        extra, _ = trimesh.sample.sample_surface(mesh, pc_points - len(dense), seed=rng)
        dense = np.concatenate([dense, np.asarray(extra, dtype=np.float64)])
    idx = rng.choice(len(dense), size=pc_points, replace=False)
    return dense[np.sort(idx)]


def resample_time_uniform(
    poses: np.ndarray, stroke_index: np.ndarray, traj_points: int
) -> tuple[np.ndarray, np.ndarray]:
    """PaintNet's sampling: ``traj_points`` poses uniform in time over the whole program.

    Indices ``round(linspace(0, T−1, traj_points))`` over all poses concatenated, ignoring
    stroke boundaries, so each stroke keeps poses in proportion to its duration. A program with
    fewer than ``traj_points`` poses is kept whole instead of repeating poses.
    """
    n = len(poses)
    if traj_points <= 0:
        raise ValueError("traj_points must be positive")
    if n <= traj_points:
        return poses.copy(), stroke_index.copy()
    idx = np.round(np.linspace(0, n - 1, traj_points)).astype(np.int64)
    return poses[idx], stroke_index[idx]


def resample_equal_spaced(
    poses_model: np.ndarray, stroke_index: np.ndarray, distance: float
) -> tuple[np.ndarray, np.ndarray]:
    """MaskPlanner's sampling: per stroke, keep a pose when it is farther than ``distance``
    (Euclidean, normalised 6-D space) from the last kept pose; the first pose is always kept.
    """
    if distance <= 0:
        raise ValueError("distance must be positive")
    keep = np.zeros(len(poses_model), dtype=bool)
    bounds = np.flatnonzero(np.diff(stroke_index) != 0) + 1
    starts = np.concatenate([[0], bounds]).astype(np.int64)
    ends = np.concatenate([bounds, [len(poses_model)]]).astype(np.int64)
    d2 = distance * distance
    for s, e in zip(starts, ends, strict=True):
        last = poses_model[s]
        keep[s] = True
        for i in range(s + 1, e):
            diff = poses_model[i] - last
            if float(diff @ diff) > d2:
                keep[i] = True
                last = poses_model[i]
    return poses_model[keep], stroke_index[keep]


def seconds_per_resampled_pose(
    stroke_index: np.ndarray, resampled_stroke_index: np.ndarray, dt_s: float
) -> float | None:
    """Spray seconds each resampled pose stands for: the program's gun-on time (``dt_s`` per
    recorded pose interval inside a stroke) over the resampled intervals inside a stroke.

    Time-uniform resampling of ``T`` poses to ``L`` gives about ``dt_s (T−1)/(L−1)``; this is
    the time per pose that per-pose timing gives a predicted segment (:class:`paintnet.program.Timing`).
    None when no resampled stroke has two poses.
    """
    si = np.asarray(stroke_index)
    ri = np.asarray(resampled_stroke_index)
    spray = dt_s * int(np.count_nonzero(si[1:] == si[:-1]))
    intervals = int(np.count_nonzero(ri[1:] == ri[:-1]))
    return spray / intervals if intervals else None
