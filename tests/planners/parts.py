"""Small generated parts for the planner tests: boxes and watertight concave voxel parts."""

from __future__ import annotations

import numpy as np
import trimesh

VOXEL_MM = 40.0


def voxel_mesh(occupied: np.ndarray, pitch_mm: float = VOXEL_MM) -> trimesh.Trimesh:
    """Watertight surface of a boolean voxel grid (one quad per filled/empty face), centred.

    Avoid diagonal-only contacts between filled cells (they give non-manifold edges).
    """
    occ = np.pad(np.asarray(occupied, dtype=bool), 1)
    quads = []
    for k in range(3):
        i, j = (k + 1) % 3, (k + 2) % 3
        for sign in (1, -1):
            neighbour = np.roll(occ, -sign, axis=k)
            cells = np.argwhere(occ & ~neighbour).astype(np.float64)
            base = cells.copy()
            base[:, k] += 1.0 if sign > 0 else 0.0
            ei, ej = np.eye(3)[i], np.eye(3)[j]
            corners = [base, base + ei, base + ei + ej, base + ej]
            if sign < 0:
                corners = corners[::-1]
            quads.append(np.stack(corners, axis=1))
    q = np.concatenate(quads)
    tris = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])
    verts = tris.reshape(-1, 3) * pitch_mm
    faces = np.arange(len(verts)).reshape(-1, 3)
    mesh = trimesh.Trimesh(verts, faces, process=True)
    mesh.apply_translation(-0.5 * (mesh.bounds[0] + mesh.bounds[1]))
    return mesh


def pocket_box() -> trimesh.Trimesh:
    """600 x 400 x 320 mm block with a 200 x 160 mm pocket, 200 mm deep, open towards +z."""
    occ = np.ones((15, 10, 8), dtype=bool)
    occ[5:10, 3:7, 3:] = False
    return voxel_mesh(occ)


def open_shelf() -> trimesh.Trimesh:
    """Open-front shelf 600 wide (x), 320 deep (y), 480 high (z): two 200 mm tall compartments
    open towards -y, boards and panels 40 mm thick."""
    occ = np.zeros((15, 8, 12), dtype=bool)
    occ[[0, -1], :, :] = True
    occ[:, -1, :] = True
    occ[:, :, [0, 6, 11]] = True
    return voxel_mesh(occ)
