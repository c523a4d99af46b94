"""The evaluation surface: a part subdivided to a maximum edge length, with what the film needs.

``trimesh.remesh.subdivide_to_size`` only *appends* midpoint vertices, so the first
``num_original`` vertices of the evaluation surface are the mesh's own vertices in file order:
per-vertex outputs in the file's order are ``film[:num_original]``, while metrics use every
evaluation vertex (a 12-triangle box has no useful vertices of its own).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from paintnet.errors import InputError
from paintnet.sim.params import SprayParams
from paintnet.sim.visibility import Occluder

MAX_EVAL_VERTICES = 5_000_000
"""Refuse resolutions that would not fit in memory (about 200 bytes per evaluation vertex)."""


@dataclass(frozen=True, eq=False)
class Surface:
    """Evaluation vertices ``(V, 3)`` mm, faces, unit vertex normals, vertex areas (mm²).

    ``vertex_areas`` is one third of the area of the faces around each vertex, so they sum to
    the part's area. ``occluder`` (Embree scene of the original mesh) is built once and shared
    by every program simulated on this part.
    """

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    vertex_areas: np.ndarray
    num_original: int
    max_edge_mm: float
    original_faces: np.ndarray
    occluder: Occluder

    @property
    def num_vertices(self) -> int:
        return len(self.vertices)

    @property
    def area_mm2(self) -> float:
        return float(self.vertex_areas.sum())


def vertex_areas_mm2(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """One third of the adjacent face areas per vertex."""
    return areas_and_normals(vertices, faces)[0]


def face_normals_angles(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit face normals ``(F, 3)`` (the winding's; zero for a degenerate face) and the corner
    angles ``(F, 3)`` of ``faces``: the weights of the angle-weighted vertex normals, here and in
    the plan's face patches (:func:`paintnet.plan.passes.patches`)."""
    tri = vertices[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])  # 2·area·unit normal
    double_area = np.linalg.norm(cross, axis=1)
    angles = np.zeros(faces.shape)
    for c in range(3):
        e1 = tri[:, (c + 1) % 3] - tri[:, c]
        e2 = tri[:, (c + 2) % 3] - tri[:, c]
        l1, l2 = np.linalg.norm(e1, axis=1), np.linalg.norm(e2, axis=1)
        cos = np.einsum("ij,ij->i", e1, e2) / np.where(l1 * l2 > 0, l1 * l2, 1.0)
        angles[:, c] = np.arccos(np.clip(cos, -1.0, 1.0))
    return cross / np.where(double_area > 0, double_area, 1.0)[:, None], angles


def areas_and_normals(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vertex areas (⅓ of adjacent face areas) and angle-weighted unit vertex normals.

    Weighting each face normal by the corner angle keeps a vertex on an edge between two flat
    sides at the bisector however the sides are triangulated. The normal follows the faces'
    winding; a vertex of only degenerate faces gets a zero normal (and hence no paint).
    """
    tri = vertices[faces]
    double_area = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    unit, angles = face_normals_angles(vertices, faces)
    n = len(vertices)
    areas = np.bincount(faces.ravel(), weights=np.repeat(double_area / 6.0, 3), minlength=n)
    normals = np.zeros((n, 3))
    for c in range(3):
        for i in range(3):
            normals[:, i] += np.bincount(
                faces[:, c], weights=unit[:, i] * angles[:, c], minlength=n
            )
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    return areas, normals / np.where(length > 0, length, 1.0)


def _as_arrays(mesh: Any) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(mesh, tuple):
        v, f = mesh
    else:
        v, f = mesh.vertices, mesh.faces
    v = np.asarray(v, dtype=np.float64)
    f = np.asarray(f, dtype=np.int64)
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3 or not len(f):
        raise InputError(f"a mesh needs (V, 3) vertices and (F, 3) faces, got {v.shape}, {f.shape}")
    if not np.isfinite(v).all():
        raise InputError("mesh has NaN or infinite vertex coordinates")
    if f.min() < 0 or f.max() >= len(v):
        raise InputError("mesh faces index vertices that do not exist")
    return v, f


def prepare_surface(mesh: Any, params: SprayParams | None = None) -> Surface:
    """Subdivide ``mesh`` (trimesh or ``(vertices, faces)``) and index it for simulation."""
    import trimesh

    params = params or SprayParams()
    v0, f0 = _as_arrays(mesh)
    tri0 = v0[f0]
    area = 0.5 * float(
        np.linalg.norm(np.cross(tri0[:, 1] - tri0[:, 0], tri0[:, 2] - tri0[:, 0]), axis=1).sum()
    )
    estimate = len(v0) + 4.0 * area / params.max_edge_mm**2
    if estimate > MAX_EVAL_VERTICES:
        raise InputError(
            f"max_edge_mm={params.max_edge_mm} would give ~{estimate:.3g} evaluation vertices on "
            f"this {area / 1e6:.3g} m² part (limit {MAX_EVAL_VERTICES:.0e}); use a larger edge"
        )
    # each pass halves the long edges; slivers may need a few more passes than log2 suggests
    longest = float(np.linalg.norm(v0[f0] - v0[np.roll(f0, 1, axis=1)], axis=2).max())
    iters = int(np.ceil(np.log2(max(longest / params.max_edge_mm, 1.0)))) + 10
    try:
        v, f = trimesh.remesh.subdivide_to_size(v0, f0, params.max_edge_mm, max_iter=iters)
    except ValueError as e:
        raise InputError(
            f"cannot subdivide the mesh to {params.max_edge_mm} mm edges ({e})"
        ) from None
    if not np.array_equal(v[: len(v0)], v0):  # the property the per-vertex outputs rely on
        raise RuntimeError("subdivision reordered the original vertices")
    areas, normals = areas_and_normals(v, f)
    return Surface(
        vertices=v,
        faces=f,
        normals=normals,
        vertex_areas=areas,
        num_original=len(v0),
        max_edge_mm=params.max_edge_mm,
        original_faces=f0,
        occluder=Occluder(v0, f0),
    )
