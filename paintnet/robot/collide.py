"""Arm and gun against the part: capsules (chains of spheres) against the part's surface.

The gun body is a cylinder from the flange to the nozzle and every arm link a cylinder between
consecutive joint origins; each is covered by spheres of its radius spaced at most half a
radius apart, and a sphere collides when a point of the part's surface lies inside it (a KD
tree over the mesh vertices plus surface samples ``spacing_mm`` apart: penetrations deeper than
about ``spacing² / (4·radius)`` are found) or, for a watertight part, when its centre is inside
the part (a gun buried in the part touches no surface). python-fcl was not needed: one batched
KD-tree query answers thousands of poses at once (trimesh + scipy, core dependencies).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


class PartCollider:
    """Sphere queries against one part mesh (mm)."""

    def __init__(self, mesh, spacing_mm: float = 15.0, seed: int = 0) -> None:
        import trimesh

        self.mesh = mesh
        area = float(mesh.area)
        count = int(min(max(2.0 * area / spacing_mm**2, 1000), 400_000))
        pts, _ = trimesh.sample.sample_surface(mesh, count, seed=seed)
        self.points = np.concatenate([np.asarray(mesh.vertices, float), pts])
        self.tree = cKDTree(self.points)
        self.watertight = bool(mesh.is_watertight)

    def surface_distance(self, centres: np.ndarray) -> np.ndarray:
        """Distance (mm) from each point ``(M, 3)`` to the nearest surface sample."""
        d, _ = self.tree.query(np.asarray(centres, float).reshape(-1, 3), k=1, workers=-1)
        return d

    def inside(self, points: np.ndarray) -> np.ndarray:
        """``(M,)`` bool: points inside a watertight part (all False for an open mesh)."""
        pts = np.asarray(points, float).reshape(-1, 3)
        if not self.watertight or not len(pts):
            return np.zeros(len(pts), dtype=bool)
        return np.asarray(self.mesh.contains(pts), dtype=bool)


def capsule_spheres(
    starts: np.ndarray, ends: np.ndarray, radii: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sphere centres covering capsules ``starts[..., k] → ends[..., k]``.

    ``starts``/``ends``: ``(N, K, 3)`` (K capsules per pose, same lengths for every pose up to
    rounding: an arm's links are rigid); ``radii`` ``(K,)``. Returns centres ``(N, M, 3)``,
    radii ``(M,)`` and the capsule index ``(M,)`` of each sphere.
    """
    length = np.linalg.norm(ends - starts, axis=2).max(axis=0) if len(starts) else np.zeros(0)
    cols, rad, owner = [], [], []
    for k in range(starts.shape[1]):
        n = int(np.ceil(length[k] / max(0.5 * radii[k], 1e-6))) + 1
        t = np.linspace(0.0, 1.0, n)
        cols.append(starts[:, k, None, :] + t[None, :, None] * (ends - starts)[:, k, None, :])
        rad.append(np.full(n, radii[k]))
        owner.append(np.full(n, k))
    if not cols:
        return np.zeros((len(starts), 0, 3)), np.zeros(0), np.zeros(0, np.int64)
    return np.concatenate(cols, axis=1), np.concatenate(rad), np.concatenate(owner)
