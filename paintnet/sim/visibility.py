"""Occlusion from the nozzle: batched segment tests with Intel Embree (via embreex).

A surface point receives paint only when the straight segment from the nozzle to it crosses no
part of the mesh. Each test is an Embree *occlusion* query on the ray nozzle→point with
``tfar = distance - ray_eps_mm``, so the point's own triangles never count. Embree works in
float32, so the scene is shifted to the part's bounding-box centre first.

trimesh's pure-Python ray fallback is ~10⁴× slower and is never used: without embreex
:func:`require_embree` raises.
"""

from __future__ import annotations

import numpy as np

from paintnet.errors import PaintNetError


class EmbreeMissingError(PaintNetError, RuntimeError):
    """Raised when the embreex ray engine is not installed."""


def require_embree() -> None:
    """Fail clearly when trimesh cannot use Embree (``pip install embreex``)."""
    import trimesh

    if not trimesh.ray.has_embree:
        raise EmbreeMissingError(
            "the paint simulator needs Embree ray casting: pip install embreex "
            "(trimesh's pure-Python fallback is far too slow)"
        )


class Occluder:
    """An Embree scene of one mesh that answers "is this segment blocked?" in batches."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray):
        require_embree()
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh

        v = np.asarray(vertices, dtype=np.float64)
        self.origin = 0.5 * (v.min(axis=0) + v.max(axis=0))
        self._scene = rtcore_scene.EmbreeScene()
        TriangleMesh(
            scene=self._scene,
            vertices=(v - self.origin).astype(np.float32),
            indices=np.asarray(faces, dtype=np.int32),
        )

    def blocked(
        self, origins: np.ndarray, directions: np.ndarray, lengths: np.ndarray
    ) -> np.ndarray:
        """True where the segment ``origin + t·direction``, ``0 < t < length``, hits the mesh.

        ``directions`` must be unit vectors; ``lengths`` ≤ 0 are never blocked.
        """
        o = (np.asarray(origins, dtype=np.float64) - self.origin).astype(np.float32)
        return self.blocked_shifted(o, directions, lengths)

    def blocked_shifted(
        self, origins: np.ndarray, directions: np.ndarray, lengths: np.ndarray
    ) -> np.ndarray:
        """:meth:`blocked` for origins already shifted by ``-self.origin`` (float32 fast path)."""
        n = len(lengths)
        out = np.zeros(n, dtype=bool)
        live = np.asarray(lengths) > 0
        if not live.any():
            return out
        if live.all():
            o, d, t = origins, directions, lengths
        else:
            o, d, t = origins[live], directions[live], lengths[live]
        res = self._scene.run(
            np.ascontiguousarray(o, dtype=np.float32),
            np.ascontiguousarray(d, dtype=np.float32),
            dists=np.ascontiguousarray(t, dtype=np.float32),
            query="OCCLUDED",
        )
        out[live] = np.asarray(res) != -1
        return out
