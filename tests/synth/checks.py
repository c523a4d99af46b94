"""Geometric checks of expert poses on a part, shared by the synth tests."""

from __future__ import annotations

import numpy as np
import trimesh


def pose_checks(
    mesh: trimesh.Trimesh, poses: np.ndarray, standoff_mm: float = 120.0
) -> dict[str, np.ndarray]:
    """Per pose: distance of the deposit point to the surface; the largest and the mean-normal
    ``d · n`` over the faces touching the deposit point (edges touch several); whether the nozzle
    is inside the part; and where the ray from the nozzle along ``d`` first hits the part."""
    p, d = poses[:, :3], poses[:, 3:]
    _, dist, _ = trimesh.proximity.closest_point(mesh, p)
    tree, tris, fn = mesh.triangles_tree, mesh.triangles, mesh.face_normals
    worst, mean = np.zeros(len(p)), np.zeros(len(p))
    for i, x in enumerate(p):
        r = dist[i] + 1e-3
        cand = np.array(list(tree.intersection(np.concatenate([x - r, x + r]))))
        cp = trimesh.triangles.closest_point(tris[cand], np.repeat(x[None], len(cand), 0))
        near = cand[np.linalg.norm(cp - x, axis=1) <= r]
        worst[i] = (fn[near] @ d[i]).max()
        s = fn[near].sum(0)
        mean[i] = s @ d[i] / np.linalg.norm(s)
    nozzle = p - standoff_mm * d
    locs, ray_idx, _ = mesh.ray.intersects_location(nozzle, d, multiple_hits=False)
    hit = np.full(len(p), np.inf)
    hit[ray_idx] = np.linalg.norm(locs - nozzle[ray_idx], axis=1)
    return {"dist": dist, "worst": worst, "mean": mean, "inside": mesh.contains(nozzle), "hit": hit}
