"""Watertight mesh builders for the synthetic parts, without a boolean-geometry library.

Two constructions cover the four categories:

* :func:`grid_solid` — a solid made of filled cells of a rectilinear (tensor-product) grid: boxes,
  window frames with through-holes and rebates, shelf units with cells and a closed back. Every
  boundary quad uses grid nodes only, so neighbouring faces always share whole edges (no
  T-junctions) and the surface is watertight by construction as long as no two filled cells
  touch along an edge only (which the designs never do).
* :func:`loft_rings` — a closed surface swept through a sequence of rings with the same number of
  points, capped by two poles: the thick-walled open containers (outer bottom, outer wall, rim,
  inner wall, floor) are one such sweep.

Both return ``trimesh.Trimesh`` objects in mm with outward-facing normals.
"""

from __future__ import annotations

import numpy as np


def refine_lines(lines: np.ndarray, max_cell_mm: float) -> tuple[np.ndarray, np.ndarray]:
    """Split every interval of sorted grid ``lines`` into pieces no longer than ``max_cell_mm``.

    Returns the refined lines and, for each refined interval, the index of the original interval
    it came from (to carry cell occupancy over).
    """
    lines = np.asarray(lines, dtype=np.float64)
    out = [lines[:1]]
    parent = []
    for i, (a, b) in enumerate(zip(lines[:-1], lines[1:], strict=True)):
        n = max(1, int(np.ceil((b - a) / max_cell_mm - 1e-9)))
        out.append(np.linspace(a, b, n + 1)[1:])
        parent.extend([i] * n)
    return np.concatenate(out), np.asarray(parent, dtype=np.int64)


def grid_solid(
    xs: np.ndarray, ys: np.ndarray, zs: np.ndarray, occupied: np.ndarray, max_cell_mm: float
):  # -> trimesh.Trimesh
    """The boundary of the filled cells of a rectilinear grid, as a watertight triangle mesh.

    Args:
        xs, ys, zs: sorted grid lines (mm) along each axis, ``nx+1``, ``ny+1``, ``nz+1`` values.
        occupied: ``(nx, ny, nz)`` bool, which cells are solid.
        max_cell_mm: refine the grid so that no face is longer than this (sampling/simulation
            want a moderately fine tessellation, not 12 huge triangles).
    """
    import trimesh

    occ = np.asarray(occupied, dtype=bool)
    rx, px = refine_lines(xs, max_cell_mm)
    ry, py = refine_lines(ys, max_cell_mm)
    rz, pz = refine_lines(zs, max_cell_mm)
    occ = occ[np.ix_(px, py, pz)]
    nx, ny, nz = occ.shape
    node = np.arange((nx + 1) * (ny + 1) * (nz + 1)).reshape(nx + 1, ny + 1, nz + 1)
    quads = []
    for axis in range(3):
        pad = [(0, 0)] * 3
        pad[axis] = (1, 1)
        o = np.pad(occ, pad)
        lo = np.take(o, np.arange(o.shape[axis] - 1), axis=axis)
        hi = np.take(o, np.arange(1, o.shape[axis]), axis=axis)
        # Faces on planes perpendicular to `axis`: plane index along axis, cell indices on the others.
        for sign, mask in ((+1, lo & ~hi), (-1, hi & ~lo)):
            idx = np.argwhere(mask)  # (k, 3): plane index along `axis`, cell indices elsewhere
            if not len(idx):
                continue
            a1, a2 = (axis + 1) % 3, (axis + 2) % 3
            corners = []
            for d1, d2 in ((0, 0), (1, 0), (1, 1), (0, 1)):
                c = idx.copy()
                c[:, a1] += d1
                c[:, a2] += d2
                corners.append(node[c[:, 0], c[:, 1], c[:, 2]])
            q = np.stack(corners, axis=1)  # normal +axis (e_a1 x e_a2 = e_axis)
            quads.append(q if sign > 0 else q[:, ::-1])
    q = np.concatenate(quads)
    faces = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])
    gx, gy, gz = np.meshgrid(rx, ry, rz, indexing="ij")
    verts = np.stack([gx.ravel(), gy.ravel(), gz.ravel()], axis=1)
    used, inverse = np.unique(faces, return_inverse=True)
    return trimesh.Trimesh(verts[used], inverse.reshape(faces.shape), process=False)


def loft_rings(rings: np.ndarray, pole_start: np.ndarray, pole_end: np.ndarray):
    """A closed surface through ``rings`` ``(K, M, 3)`` (each ring a closed loop of M points),
    closed by a triangle fan to ``pole_start`` before the first ring and ``pole_end`` after the
    last. Normals are flipped if needed so that they face outwards (positive volume).
    """
    import trimesh

    rings = np.asarray(rings, dtype=np.float64)
    k, m, _ = rings.shape
    verts = np.concatenate([pole_start[None], rings.reshape(-1, 3), pole_end[None]])
    ring_idx = 1 + np.arange(k * m).reshape(k, m)
    j = np.arange(m)
    jn = (j + 1) % m
    a = ring_idx[:-1][:, j]
    b = ring_idx[:-1][:, jn]
    c = ring_idx[1:][:, jn]
    d = ring_idx[1:][:, j]
    side = np.concatenate(
        [np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)]
    )
    first = np.stack([np.zeros(m, np.int64), ring_idx[0][jn], ring_idx[0][j]], -1)
    last = np.stack([np.full(m, len(verts) - 1), ring_idx[-1][j], ring_idx[-1][jn]], -1)
    faces = np.concatenate([first, side, last])
    mesh = trimesh.Trimesh(verts, faces, process=False)
    if mesh.volume < 0:
        mesh = trimesh.Trimesh(verts, faces[:, ::-1], process=False)
    return mesh
