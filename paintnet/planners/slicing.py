"""Geometry of the plane-slicer raster: principal axes, gun sides, and the visible pass pieces.

A *side* is one approach direction of the gun: the gun sits far out along ``axis`` and sprays
along ``-axis``. For each side the mesh is cut by parallel planes that contain the approach
axis (normal ``cut``), so each cut is one raster pass seen from the gun, running along
``travel``. Only surface facing the gun (``n · axis > cos(max_tilt)``) and visible from it (a
ray from the point out along ``axis`` hits nothing) is kept. Because the kept points of one
plane are then a height field over ``travel``, sorting them along ``travel`` orders them, and
breaks in 3-D distance split them into pieces: no edge chaining or topological sort is needed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import trimesh

DEGENERATE_REL_TOL = 1e-3
"""Eigenvalues closer than this (relative to the largest) span one subspace whose axes PCA
cannot fix (a cube, a square plate): those are chosen from the face normals instead."""


@dataclass(frozen=True)
class Side:
    """One approach direction of the gun and the raster frame used from it (unit vectors)."""

    name: str
    axis: np.ndarray
    """Points from the part towards the gun; the spray direction is ``-axis``."""
    travel: np.ndarray
    """Direction along a pass (inside every cutting plane)."""
    cut: np.ndarray
    """Normal of the cutting planes; passes are ``spacing`` apart along it."""


@dataclass(frozen=True)
class Piece:
    """A continuous run of visible surface on one pass, ordered along the side's travel axis."""

    points: np.ndarray
    """``(n, 3)`` mm, on the surface."""
    normals: np.ndarray
    """``(n, 3)`` unit face normals at the points (outward, or towards the gun if two-sided)."""
    on_surface: np.ndarray = None  # type: ignore[assignment]  # None -> all True (__post_init__)
    """``(n,)`` bool, False at points added to bridge gaps or link passes (all True if None)."""

    def __post_init__(self) -> None:
        if self.on_surface is None:
            object.__setattr__(self, "on_surface", np.ones(len(self.points), dtype=bool))

    @property
    def length_mm(self) -> float:
        return float(np.linalg.norm(np.diff(self.points, axis=0), axis=1).sum())

    def reversed(self) -> Piece:
        return Piece(
            self.points[::-1].copy(), self.normals[::-1].copy(), self.on_surface[::-1].copy()
        )


def _triangle_moments(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray, float]:
    """Area-weighted mean and covariance of the surface (uniform density on every triangle).

    For a triangle with corners a, b, c the second moment of the uniform distribution is
    ``(a aᵀ + b bᵀ + c cᵀ + s sᵀ) / 12`` with ``s = a + b + c``, so the result is exact and does not
    depend on how finely the mesh is triangulated (vertex PCA, as noether does, does).
    """
    tri = np.asarray(mesh.triangles, dtype=np.float64)
    area = np.asarray(mesh.area_faces, dtype=np.float64)
    total = float(area.sum())
    s = tri.sum(axis=1)
    mean = (area[:, None] * s / 3.0).sum(axis=0) / total
    second = np.einsum("f,fki,fkj->ij", area, tri, tri) + np.einsum("f,fi,fj->ij", area, s, s)
    cov = second / (12.0 * total) - np.outer(mean, mean)
    return mean, 0.5 * (cov + cov.T), total


def _fix_sign(v: np.ndarray) -> np.ndarray:
    """Deterministic sign: the largest-magnitude component is positive."""
    return v if v[np.argmax(np.abs(v))] >= 0 else -v


def _split_degenerate(basis: np.ndarray, normal_tensor: np.ndarray) -> np.ndarray:
    """Orthonormal axes of a degenerate subspace, aligned with the dominant face normals.

    ``basis`` is ``(k, 3)`` (rows span the subspace). The area-weighted normal tensor restricted
    to it picks the directions surfaces face most (a square plate's edges, a cube's faces); if
    that is degenerate too, the mesh frame's x, y, z are projected in, in that order.
    """
    k = len(basis)
    small = basis @ normal_tensor @ basis.T
    w, v = np.linalg.eigh(0.5 * (small + small.T))
    if k == 1 or np.ptp(w) > DEGENERATE_REL_TOL * max(abs(w).max(), 1e-300):
        return (v[:, ::-1].T) @ basis
    out: list[np.ndarray] = []
    for e in np.eye(3):
        x = basis.T @ (basis @ e)
        for o in out:
            x = x - (x @ o) * o
        if np.linalg.norm(x) > 1e-6:
            out.append(x / np.linalg.norm(x))
        if len(out) == k:
            break
    return np.array(out)


def principal_axes(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Principal axes of the area-weighted surface, largest variance first.

    Returns ``(center (3,), axes (3, 3) rows, variances (3,))``; axes are orthonormal and
    right-handed with deterministic signs.
    """
    center, cov, _ = _triangle_moments(mesh)
    w, v = np.linalg.eigh(cov)
    order = np.argsort(-w, kind="stable")
    w, axes = w[order], v[:, order].T
    n = np.asarray(mesh.face_normals, dtype=np.float64)
    normal_tensor = np.einsum("f,fi,fj->ij", np.asarray(mesh.area_faces), n, n)
    scale = max(float(w[0]), 1e-300)
    groups: list[list[int]] = [[0]]
    for i in (1, 2):
        if abs(w[i] - w[groups[-1][-1]]) <= DEGENERATE_REL_TOL * scale:
            groups[-1].append(i)
        else:
            groups.append([i])
    fixed: list[np.ndarray] = []
    for g in groups:
        block = axes[g]
        fixed.extend(_split_degenerate(block, normal_tensor) if len(g) > 1 else block)
    a = np.array([_fix_sign(x / np.linalg.norm(x)) for x in fixed])
    a[2] = np.cross(a[0], a[1])
    return center, a, w


SIDE_SETS = ("pca6", "pca2", "xyz6")


def make_sides(axes: np.ndarray, sides: str) -> list[Side]:
    """The gun sides for a side set.

    ``pca6``: ± each principal axis (a closed part seen from six sides). ``pca2``: ± the smallest
    axis only (noether's single mesh normal, both faces of a plate). ``xyz6``: ± the mesh frame
    axes, for parts whose file frame is meaningful. Passes run along the larger of the two other
    axes (fewer, longer passes), the planes are cut along the remaining one.
    """
    idx: tuple[int, ...]
    if sides == "xyz6":
        axes, idx = np.eye(3), (0, 1, 2)
    elif sides == "pca6":
        idx = (0, 1, 2)
    elif sides == "pca2":
        idx = (2,)
    else:
        raise ValueError(f"unknown side set {sides!r}; use one of {SIDE_SETS}")
    out = []
    for k in idx:
        i, j = (m for m in range(3) if m != k)
        label = "xyz"[k] if sides == "xyz6" else f"e{k + 1}"
        for sign, sym in ((1.0, "+"), (-1.0, "-")):
            out.append(Side(sym + label, sign * axes[k], axes[i].copy(), axes[j].copy()))
    return out


def plane_offsets(values: np.ndarray, spacing_mm: float) -> np.ndarray:
    """Offsets of the cutting planes over the span of ``values``: centred, ``spacing_mm`` apart.

    ``ceil(span / spacing)`` planes leave at most half a spacing between the outer passes and the
    span's ends (exactly half when the span is a multiple of the spacing).
    """
    lo, hi = float(values.min()), float(values.max())
    n = max(1, math.ceil((hi - lo) / spacing_mm - 1e-9))
    return 0.5 * (lo + hi) + (np.arange(n) - 0.5 * (n - 1)) * spacing_mm


def _densify(segments: np.ndarray, step_mm: float) -> tuple[np.ndarray, np.ndarray]:
    """Points every ``<= step_mm`` along ``(m, 2, 3)`` segments; returns points and segment ids."""
    lengths = np.linalg.norm(segments[:, 1] - segments[:, 0], axis=1)
    counts = np.maximum(1, np.ceil(lengths / step_mm).astype(np.int64)) + 1
    seg = np.repeat(np.arange(len(segments)), counts)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    frac = (np.arange(counts.sum()) - np.repeat(starts, counts)) / np.repeat(counts - 1, counts)
    p0, p1 = segments[seg, 0], segments[seg, 1]
    return p0 + frac[:, None] * (p1 - p0), seg


TILT_RAD = 1e-3
"""Tilt of the two extra rays of :func:`visible_from` (see there)."""


def _perpendiculars(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors perpendicular to each unit ``d`` and to each other."""
    e = np.eye(3)[np.argmin(np.abs(d), axis=1)]
    t1 = np.cross(d, e)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    return t1, np.cross(d, t1)


def visible_from(
    mesh: trimesh.Trimesh, points: np.ndarray, directions: np.ndarray, eps_mm: float
) -> np.ndarray:
    """``(n,)`` bool: a ray from each point out along its direction (unit) misses the mesh.

    The ray starts ``eps_mm`` off the point so that it does not hit the face it starts on.
    Embree works in float32 and reports spurious hits for rays that lie in a face's plane (a ray
    from a box edge along the neighbouring face), so a point counts as hidden only when the ray
    and two rays tilted by ``TILT_RAD`` in perpendicular directions all hit: at least one tilted
    ray leaves any plane that contains the original one.
    """
    if len(points) == 0:
        return np.zeros(0, dtype=bool)
    d = np.ascontiguousarray(directions, dtype=np.float64)
    origins = points + eps_mm * d
    hidden = np.asarray(mesh.ray.intersects_any(origins, d), dtype=bool)
    idx = np.flatnonzero(hidden)
    if len(idx):
        for t in _perpendiculars(d[idx]):
            still = np.asarray(mesh.ray.intersects_any(origins[idx], d[idx] + TILT_RAD * t), bool)
            hidden[idx] &= still
            if not hidden[idx].any():
                break
    return ~hidden


def slice_side(
    mesh: trimesh.Trimesh,
    side: Side,
    spacing_mm: float,
    max_tilt_rad: float,
    step_mm: float,
    eps_mm: float,
    normal_sign: float = 1.0,
    two_sided: bool = False,
) -> list[list[Piece]]:
    """The raster passes of one side: for each cutting plane, its visible pieces along travel.

    Planes are ``spacing_mm`` apart across the span of the faces that face the gun; empty
    passes are kept as empty lists so that pass indices match plane offsets. ``normal_sign``
    ``-1`` turns an inside-out mesh's normals outwards. ``two_sided``
    treats every face as facing both ways (normals flipped towards the gun): meshes with
    inconsistent winding and open sheets then still work, and on a closed part the visibility
    test drops the inner side anyway.
    """
    normals = normal_sign * np.asarray(mesh.face_normals, dtype=np.float64)
    if two_sided:
        normals = normals * np.where(normals @ side.axis < 0, -1.0, 1.0)[:, None]
    facing = np.flatnonzero(normals @ side.axis > math.cos(max_tilt_rad))
    if len(facing) == 0:
        return []
    verts = np.asarray(mesh.vertices)[np.unique(np.asarray(mesh.faces)[facing])]
    offsets = plane_offsets(verts @ side.cut, spacing_mm)
    from trimesh.intersections import mesh_plane

    passes: list[list[Piece]] = []
    for off in offsets:
        segs, faces = mesh_plane(
            mesh, side.cut, off * side.cut, return_faces=True, local_faces=facing
        )
        segs = np.asarray(segs, dtype=np.float64).reshape(-1, 2, 3)
        if len(segs) == 0:
            passes.append([])
            continue
        pts, seg = _densify(segs, step_mm)
        nrm = normals[np.asarray(faces)[seg]]
        keep = visible_from(mesh, pts, np.broadcast_to(side.axis, pts.shape), eps_mm)
        pts, nrm = pts[keep], nrm[keep]
        passes.append(_split_pieces(pts, nrm, side, step_mm, eps_mm))
    return passes


def _split_pieces(
    pts: np.ndarray, nrm: np.ndarray, side: Side, step_mm: float, tol_mm: float
) -> list[Piece]:
    """Order visible points of one plane along travel and cut them where they jump in 3-D."""
    if len(pts) == 0:
        return []
    depth = pts @ side.axis
    order = np.lexsort((-depth, pts @ side.travel))
    pts, nrm = pts[order], nrm[order]
    gap = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    dup = np.concatenate([[False], gap <= tol_mm])
    pts, nrm = pts[~dup], nrm[~dup]
    gap = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    cuts = np.flatnonzero(gap > 1.5 * step_mm) + 1
    pieces = []
    for p, n in zip(np.split(pts, cuts), np.split(nrm, cuts), strict=True):
        if len(p) >= 2:
            pieces.append(Piece(p, n))
    return pieces
