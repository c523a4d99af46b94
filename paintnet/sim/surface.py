"""The evaluation surface: the part at a resolution tied to the spray footprint.

A coarse mesh is subdivided until no edge is longer than ``max_edge_mm`` (a fifth of the
footprint radius by default). ``trimesh.remesh.subdivide_to_size`` only *appends* midpoint
vertices, so the first ``num_original`` vertices of the evaluation surface are the mesh's own
vertices in file order: per-vertex outputs in the file's order are ``film[:num_original]``,
while metrics use every evaluation vertex (a 12-triangle box has no useful vertices of its own).

A mesh much finer than that (a scan, a 1 M-face CAD export: more than ``DENSE_FACTOR``
vertices per ``eval_cell_mm²``, 10 mm by default) is *clustered* instead: one evaluation vertex
per cubic cell and facing (:func:`cluster_surface`), about as many as a coarse mesh subdivided
to 20 mm edges has, so the simulator's and the planner's cost follows the part's area, not its
triangle count (the film hardly varies within a tenth of the footprint radius). Then ``num_original`` is 0 and ``mesh_vertex_map`` gives
each mesh vertex its evaluation vertex (:attr:`Surface.film_at_mesh_vertices`). Occlusion
always uses the mesh itself.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

import numpy as np

from paintnet.errors import InputError
from paintnet.sim.params import SprayParams
from paintnet.sim.visibility import Occluder

log = logging.getLogger(__name__)

MAX_EVAL_VERTICES = 5_000_000
"""Refuse resolutions that would not fit in memory (about 200 bytes per evaluation vertex)."""

DENSE_FACTOR = 4.0
"""Cluster the surface when its vertices are this many times denser than one per
``eval_cell_mm²`` (one per 25 mm² by default; the synthetic parts, subdivided to 20 mm edges,
have one per 60-170 mm², so they are never clustered and their figures do not change)."""

FACING_CELLS = 6
"""Normals are binned on a cube map of 6 x FACING_CELLS² cells (< 20° each), so the two sides
of a thin wall and the faces of a sharp edge never share an evaluation vertex."""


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
    original_vertices: np.ndarray | None = None
    mesh_vertex_map: np.ndarray | None = None
    """Clustered surfaces: the evaluation vertex of each mesh vertex (-1: in no face)."""
    cell_mm: float | None = None
    """Clustered surfaces: the cell size; None when the surface is the subdivided mesh."""

    @property
    def num_vertices(self) -> int:
        return len(self.vertices)

    @property
    def mesh_vertices(self) -> np.ndarray:
        """The part's own vertices, in file order."""
        if self.original_vertices is not None:
            return self.original_vertices
        return self.vertices[: self.num_original]

    def at_mesh_vertices(self, values: np.ndarray) -> np.ndarray:
        """Per-evaluation-vertex ``values`` at the mesh's own vertices, in file order (a
        clustered surface: the value of the vertex's cell; 0 for a vertex in no face)."""
        values = np.asarray(values)
        if self.mesh_vertex_map is None:
            return values[: self.num_original]
        m = self.mesh_vertex_map
        return np.where(m >= 0, values[np.maximum(m, 0)], 0)

    def describe(self) -> dict[str, Any]:
        """The resolution the figures were evaluated at (for reports)."""
        return {
            "mesh_vertices": len(self.mesh_vertices),
            "eval_vertices": self.num_vertices,
            "eval_faces": len(self.faces),
            "max_edge_mm": self.max_edge_mm,
            "resolution": (
                f"clustered: one vertex per {self.cell_mm:g} mm cell and facing"
                if self.cell_mm is not None
                else f"mesh subdivided to edges <= {self.max_edge_mm:g} mm"
            ),
            "eval_cell_mm": self.cell_mm,
            "area_mm2": self.area_mm2,
        }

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


def facing_bins(normals: np.ndarray, cells: int = FACING_CELLS) -> np.ndarray:
    """Cube-map bin of each unit normal: dominant axis and sign, then a ``cells`` x ``cells``
    grid on that face (opposite normals always land in different bins)."""
    n = np.asarray(normals, dtype=np.float64)
    axis = np.argmax(np.abs(n), axis=1)
    rows = np.arange(len(n))
    major = n[rows, axis]
    sign = (major < 0).astype(np.int64)
    scale = np.where(np.abs(major) > 0, np.abs(major), 1.0)
    u = n[rows, (axis + 1) % 3] / scale
    w = n[rows, (axis + 2) % 3] / scale
    iu = np.clip(((u + 1) * 0.5 * cells).astype(np.int64), 0, cells - 1)
    iw = np.clip(((w + 1) * 0.5 * cells).astype(np.int64), 0, cells - 1)
    return ((axis * 2 + sign) * cells + iu) * cells + iw


def cluster_surface(
    vertices: np.ndarray,
    faces: np.ndarray,
    normals: np.ndarray,
    areas: np.ndarray,
    cell_mm: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Vertex clustering: one vertex per cubic cell of ``cell_mm`` and facing bin.

    Each cluster keeps the area of its members (the part's area is kept exactly), their
    area-weighted mean normal and, as its position, the member nearest their mean (a point on
    the part, so occlusion rays end on the surface). Faces are re-indexed to clusters; those
    that collapse or repeat are dropped (they only serve the patches and the pictures).
    Returns ``(vertices, faces, normals, areas, cluster of each input vertex)``.
    """
    v = np.asarray(vertices, dtype=np.float64)
    lo = v.min(axis=0)
    ijk = np.floor((v - lo) / cell_mm).astype(np.int64)
    dims = ijk.max(axis=0) + 1
    nb = 6 * FACING_CELLS**2
    key = ((ijk[:, 0] * dims[1] + ijk[:, 1]) * dims[2] + ijk[:, 2]) * nb + facing_bins(normals)
    _, first, inv = np.unique(key, return_index=True, return_inverse=True)
    rank = np.empty(len(first), dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(first))  # order of first vertex
    cid = rank[inv.ravel()]
    n = len(first)
    a = np.bincount(cid, weights=areas, minlength=n)
    count = np.bincount(cid, minlength=n)
    w = np.where(a[cid] > 0, areas, 1.0)  # zero-area clusters: the plain mean
    wsum = np.bincount(cid, weights=w, minlength=n)
    sums = [np.bincount(cid, weights=w * v[:, i], minlength=n) for i in range(3)]
    mean = np.stack(sums, 1) / wsum[:, None]
    d = np.einsum("ij,ij->i", v - mean[cid], v - mean[cid])
    order = np.lexsort((d, cid))
    rep = order[np.concatenate([[0], np.cumsum(count)[:-1]])]
    nrm = np.stack(
        [np.bincount(cid, weights=areas * normals[:, i], minlength=n) for i in range(3)], 1
    )
    length = np.linalg.norm(nrm, axis=1)
    nrm = np.where(length[:, None] > 0, nrm / np.where(length > 0, length, 1.0)[:, None],
                   normals[rep])  # fmt: skip
    fc = cid[np.asarray(faces, dtype=np.int64)]
    ok = (fc[:, 0] != fc[:, 1]) & (fc[:, 1] != fc[:, 2]) & (fc[:, 0] != fc[:, 2])
    fc = fc[ok]
    srt = np.sort(fc, axis=1)
    if n**3 < 2**63:  # one integer per face: np.unique on 1-D keys is many times faster
        _, keep = np.unique((srt[:, 0] * n + srt[:, 1]) * n + srt[:, 2], return_index=True)
    else:
        _, keep = np.unique(srt, axis=0, return_index=True)
    fc = fc[np.sort(keep)]
    # A face joins three cluster positions, each anywhere in its cell, so on slivers (a
    # tube's long thin faces) it may come out wound backwards or folded: wind each face as its
    # corners' normals say and drop those more than 60° off them (connectivity, not area).
    pos = v[rep]
    fn, _ = face_normals_angles(pos, fc)
    agree = np.einsum("ij,ij->i", fn, unit_or_zero(nrm[fc].sum(axis=1)))
    fc = np.where((agree < 0)[:, None], fc[:, ::-1], fc)
    return pos, fc[np.abs(agree) >= 0.5], nrm, a, cid


def unit_or_zero(x: np.ndarray) -> np.ndarray:
    """Rows scaled to unit length; zero rows stay zero."""
    length = np.linalg.norm(x, axis=1, keepdims=True)
    return x / np.where(length > 0, length, 1.0)


def prepare_surface(mesh: Any, params: SprayParams | None = None) -> Surface:
    """The evaluation surface of ``mesh`` (trimesh or ``(vertices, faces)``): subdivided, or
    clustered when much finer than the footprint needs (module docstring)."""
    import trimesh

    params = params or SprayParams()
    v0, f0 = _as_arrays(mesh)
    tri0 = v0[f0]
    area = 0.5 * float(
        np.linalg.norm(np.cross(tri0[:, 1] - tri0[:, 0], tri0[:, 2] - tri0[:, 0]), axis=1).sum()
    )
    del tri0
    cell = params.eval_cell_mm
    estimate = min(len(v0), DENSE_FACTOR * area / cell**2) if cell > 0 else len(v0)
    estimate += 4.0 * area / params.max_edge_mm**2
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
    occluder = Occluder(v0, f0)
    used = np.bincount(f.ravel(), minlength=len(v)) > 0
    if cell <= 0 or area / max(int(used.sum()), 1) >= cell**2 / DENSE_FACTOR:
        return Surface(
            vertices=v,
            faces=f,
            normals=normals,
            vertex_areas=areas,
            num_original=len(v0),
            max_edge_mm=params.max_edge_mm,
            original_faces=f0,
            occluder=occluder,
        )
    idx = np.flatnonzero(used)  # vertices in no face carry no area: leave them out
    remap = np.full(len(v), -1, dtype=np.int64)
    remap[idx] = np.arange(len(idx))
    cv, cf, cn, ca, cid = cluster_surface(v[idx], remap[f], normals[idx], areas[idx], cell)
    vertex_map = np.full(len(v0), -1, dtype=np.int64)
    own = idx < len(v0)
    vertex_map[idx[own]] = cid[own]
    log.info(
        "evaluation surface: %d vertices, one per %g mm cell and facing (the mesh has %d "
        "vertices, %.3g mm² each on average)",
        len(cv), cell, len(v0), area / len(v0),
    )  # fmt: skip
    return Surface(
        vertices=cv,
        faces=cf,
        normals=cn,
        vertex_areas=ca,
        num_original=0,
        max_edge_mm=params.max_edge_mm,
        original_faces=f0,
        occluder=occluder,
        original_vertices=v0,
        mesh_vertex_map=vertex_map,
        cell_mm=cell,
    )
