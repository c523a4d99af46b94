"""The slow, obvious simulator: every gun position against every vertex, no spatial index.

Reference for tests and benchmarks only. ``occlusion="numpy"`` tests every segment against every
triangle with Möller–Trumbore in float64 (independent of Embree; tiny meshes only),
``occlusion="embree"`` uses the same ray engine as the fast path (the benchmark's all-pairs
baseline).
"""

from __future__ import annotations

import numpy as np

from paintnet.sim.deposition import transfer_rate_um_s
from paintnet.sim.params import SprayParams
from paintnet.sim.path import GunSamples
from paintnet.sim.surface import Surface


def segments_blocked_numpy(
    origins: np.ndarray,
    directions: np.ndarray,
    lengths: np.ndarray,
    vertices: np.ndarray,
    faces: np.ndarray,
) -> np.ndarray:
    """True where ``origin + t·dir`` (0 < t < length) crosses any triangle (all pairs)."""
    tri = vertices[faces]  # (F, 3, 3)
    e1 = tri[:, 1] - tri[:, 0]
    e2 = tri[:, 2] - tri[:, 0]
    out = np.zeros(len(origins), dtype=bool)
    for i in range(len(origins)):
        if lengths[i] <= 0:
            continue
        d = directions[i]
        pv = np.cross(d, e2)
        det = np.einsum("ij,ij->i", e1, pv)
        ok = np.abs(det) > 1e-12
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        tv = origins[i] - tri[:, 0]
        bu = np.einsum("ij,ij->i", tv, pv) * inv
        qv = np.cross(tv, e1)
        bv = (qv @ d) * inv
        t = np.einsum("ij,ij->i", e2, qv) * inv
        hit = ok & (bu >= 0) & (bv >= 0) & (bu + bv <= 1) & (t > 0) & (t < lengths[i])
        out[i] = bool(hit.any())
    return out


def naive_film_um(
    surface: Surface,
    samples: GunSamples,
    params: SprayParams,
    occlusion: str = "numpy",
    original_faces: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """Film (µm per evaluation vertex) by brute force over all (position, vertex) pairs.

    ``original_faces`` = ``(vertices, faces)`` of the occluding mesh for ``occlusion="numpy"``
    (default: the evaluation surface itself).
    """
    nv = surface.num_vertices
    film = np.zeros(nv)
    nozzles = samples.nozzles(params.standoff_mm)
    occ_v, occ_f = original_faces or (surface.vertices, surface.faces)
    for k in range(len(samples)):
        g = np.broadcast_to(nozzles[k], (nv, 3))
        d = np.broadcast_to(samples.directions[k], (nv, 3))
        rate, u, dist = transfer_rate_um_s(surface.vertices, surface.normals, g, d, params)
        if params.occlusion:
            live = rate > 0
            lengths = np.where(live, dist - params.ray_eps_mm, 0.0)
            if occlusion == "numpy":
                blocked = segments_blocked_numpy(g, u, lengths, occ_v, occ_f)
            elif occlusion == "embree":
                blocked = surface.occluder.blocked(g, u, lengths)
            else:
                raise ValueError(f"unknown occlusion backend {occlusion!r}")
            rate = np.where(blocked, 0.0, rate)
        film += rate * samples.dt_s[k]
    return film
