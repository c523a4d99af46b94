"""A sketch program given as a file (``paintnet plan --sketch``): is it of this part?

A trajectory of another part, or one in other units or another frame, would otherwise be
refined and completed into a plan that quietly ignores it; the check turns that into a
one-line error naming the file.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from paintnet.errors import InputError
from paintnet.program import Program

NEAR_PART_MM = 1000.0
"""A sketch with no pose within this distance of the part's surface is refused."""
SAMPLE_SPACING_MM = 50.0
MAX_SURFACE_SAMPLES = 2_000_000
"""More surface samples than this widens the spacing (the check stays cheap on huge parts)."""
QUERY_CHUNK = 1024


def surface_samples(vertices: np.ndarray, faces: np.ndarray, spacing_mm: float) -> np.ndarray:
    """Points on the surface such that every surface point lies within ``spacing_mm`` of one.

    The vertices, plus, on each face whose longest edge exceeds the spacing, a barycentric grid
    of ``n = ceil(edge / spacing)`` divisions: its sub-triangles have edges ≤ the spacing, and
    a point of a triangle is no farther from its nearest corner than the longest edge.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    out = [v]
    if len(f) == 0:
        return v
    tri = v[f]
    edge = np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2).max(axis=1)
    n = np.ceil(edge / spacing_mm).astype(np.int64)
    for k in np.unique(n[n > 1]):
        i, j = np.meshgrid(np.arange(k + 1), np.arange(k + 1), indexing="ij")
        keep = i + j <= k
        w = np.stack([i[keep], j[keep], k - i[keep] - j[keep]], axis=1) / k  # (m, 3)
        out.append(np.einsum("mc,fcd->fmd", w, tri[n == k]).reshape(-1, 3))
    return np.concatenate(out)


def _spacing_for(vertices: np.ndarray, faces: np.ndarray) -> float:
    """:data:`SAMPLE_SPACING_MM`, widened so the grid stays under :data:`MAX_SURFACE_SAMPLES`
    (≈ 2·area/spacing² grid points)."""
    tri = np.asarray(vertices, dtype=np.float64)[np.asarray(faces, dtype=np.int64)]
    area = 0.5 * float(
        np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum()
    )
    budget = max(MAX_SURFACE_SAMPLES - len(vertices), MAX_SURFACE_SAMPLES // 2)
    return max(SAMPLE_SPACING_MM, math.sqrt(4.0 * area / budget))


def check_sketch_near_part(
    program: Program, mesh: Any, path: str | Path, near_mm: float = NEAR_PART_MM
) -> None:
    """Raise :class:`InputError` naming ``path`` when every pose's deposit point is more than
    ``near_mm`` from the surface of ``mesh`` (a trimesh, in mm).

    Distances go to surface samples at most ``spacing`` apart (:func:`surface_samples`), so a
    pose's true distance is at least the sampled one minus the spacing: the file is refused
    only when even that lower bound exceeds ``near_mm``, never for a pose that is near (a pose
    up to ``near_mm + spacing`` away may pass).
    """
    from scipy.spatial import cKDTree

    if program.num_poses == 0:
        raise InputError("the sketch has no poses", path)
    spacing = _spacing_for(mesh.vertices, mesh.faces)
    tree = cKDTree(surface_samples(mesh.vertices, mesh.faces, spacing))
    # a pose is near when a sample is within near + spacing; one such pose settles it, and the
    # bound keeps far queries cheap (a k-d tree query far from every sample searches widely)
    bound = near_mm + spacing
    points = program.poses[:, :3]
    for start in range(0, len(points), QUERY_CHUNK):
        d, _ = tree.query(points[start : start + QUERY_CHUNK], distance_upper_bound=bound)
        if np.isfinite(d).any():
            return
    raise InputError(
        f"every pose of the sketch is more than {near_mm / 1000:g} m from the part's surface: "
        "a program of another part, or in other units or another frame?",
        path,
    )
