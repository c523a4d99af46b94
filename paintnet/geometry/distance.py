"""Distance from points to a triangle surface, exact where it matters and fast in bulk.

Clearance checks ask one question for thousands of points: is any point of the surface closer
than ``radius``? A KD tree over the vertices answers most points at once: the nearest vertex is
at ``d_v`` ≥ the true distance ``d``, and every point of a triangle lies within its longest edge
of each of its vertices, so ``d ≥ d_v − e`` for the surface's longest edge ``e``. Points with
``d_v < radius`` are near, points with ``d_v ≥ radius + e`` are clear; only the band between is
decided exactly, against the triangles with a vertex within ``radius + e`` (the closest triangle,
if it is within ``radius``, is among them), with the closest-point-on-triangle formula.
"""

from __future__ import annotations

import numpy as np

PAIRS_PER_CHUNK = 200_000


class SurfaceDistance:
    """Exact near/clear queries against one triangle surface (vertices ``(V, 3)``, faces
    ``(F, 3)``), e.g. the simulator's evaluation surface (short edges: few exact pairs)."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray) -> None:
        from scipy import sparse
        from scipy.spatial import cKDTree

        self.vertices = np.asarray(vertices, dtype=np.float64)
        self.faces = np.asarray(faces, dtype=np.int64)
        self.tree = cKDTree(self.vertices)
        tri = self.vertices[self.faces]
        edges = np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2)
        self.max_edge_mm = float(edges.max()) if len(edges) else 0.0
        nf = len(self.faces)
        rows = self.faces.ravel()
        cols = np.repeat(np.arange(nf), 3)
        self._faces_of = sparse.csr_matrix(
            (np.ones(len(rows), dtype=bool), (rows, cols)), shape=(len(self.vertices), nf)
        )

    def nearest_vertex(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance to the nearest vertex and its index, per point."""
        d, j = self.tree.query(np.asarray(points, dtype=np.float64).reshape(-1, 3))
        return d, j

    def near(self, points: np.ndarray, radius_mm: float) -> np.ndarray:
        """``(n,)`` bool: some point of the surface lies closer than ``radius_mm``."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if len(pts) == 0 or len(self.faces) == 0:
            return np.zeros(len(pts), dtype=bool)
        d_v, _ = self.tree.query(pts, distance_upper_bound=radius_mm + self.max_edge_mm)
        out = d_v < radius_mm
        unsure = np.flatnonzero(~out & np.isfinite(d_v))
        if len(unsure):
            out[unsure] = self.distance(pts[unsure], radius_mm) < radius_mm
        return out

    def distance(self, points: np.ndarray, within_mm: float) -> np.ndarray:
        """Exact distance of each point to the surface where it is below ``within_mm``;
        ``inf`` for points farther away."""
        import trimesh

        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        out = np.full(len(pts), np.inf)
        if len(pts) == 0 or len(self.faces) == 0:
            return out
        balls = self.tree.query_ball_point(pts, within_mm + self.max_edge_mm)
        pi, fi = [], []
        for i, vs in enumerate(balls):
            if vs:
                f = np.unique(self._faces_of[vs].indices)
                pi.append(np.full(len(f), i))
                fi.append(f)
        if not pi:
            return out
        p_idx, f_idx = np.concatenate(pi), np.concatenate(fi)
        for lo in range(0, len(p_idx), PAIRS_PER_CHUNK):
            sl = slice(lo, lo + PAIRS_PER_CHUNK)
            q = trimesh.triangles.closest_point(
                self.vertices[self.faces[f_idx[sl]]], pts[p_idx[sl]]
            )
            dist = np.linalg.norm(q - pts[p_idx[sl]], axis=1)
            np.minimum.at(out, p_idx[sl], dist)
        out[out >= within_mm] = np.inf
        return out
