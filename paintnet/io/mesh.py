"""Loading parts: triangle meshes (OBJ, PLY, STL, STEP) and scanned point clouds (PLY, XYZ, NPY).

Meshes are loaded with ``process=False`` so the vertex order is the file's, which is what the
per-vertex outputs (film thickness, ...) refer to. Every problem is an :class:`InputError`.

Units: ``units="auto"`` reads a part in millimetres when its largest side is 20 mm - 20 m, and
otherwise picks metres (largest side up to 3) or inches (3 - 20) and logs the choice; ``mm``,
``cm``, ``m`` and ``in`` force the unit. The loaded part is always in millimetres, in the file's
own frame scaled by that one factor, and so is every program planned on it.

Scanned and real-world meshes (non-manifold edges, duplicate or zero-area faces, inconsistent
winding) are used with one warning saying what was found and what :func:`repair_mesh` did;
``strict=True`` (``--strict-mesh``) refuses them instead. See docs/MESHES.md.
"""

from __future__ import annotations

import contextlib
import io
import logging
import os
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from paintnet.errors import InputError

if TYPE_CHECKING:
    import trimesh

log = logging.getLogger(__name__)

STEP_SUFFIXES = (".step", ".stp")
MESH_SUFFIXES = (".obj", ".ply", ".stl", *STEP_SUFFIXES)
CLOUD_SUFFIXES = (".ply", ".xyz", ".npy", ".txt")

PLAUSIBLE_EXTENT_MM = (20.0, 20000.0)
"""A part whose largest bounding-box side is outside this range is probably not in mm."""

UNIT_MM = {"mm": 1.0, "cm": 10.0, "m": 1000.0, "in": 25.4}
"""Millimetres per file unit."""

AUTO_METRES_UP_TO = 3.0
"""``units="auto"``: a part whose largest side is below 20 is read in metres up to this size
(parts up to 3 m), and in inches above it (3 - 20 in, 76 - 508 mm)."""

STEP_TOLERANCE_MM = 0.1
"""STEP tessellation: largest distance between a triangle and the CAD surface (chord error)."""
STEP_ANGULAR_TOLERANCE_RAD = 0.25
"""STEP tessellation: largest angle between the normals of neighbouring triangles on a curve."""


def check_scale_mm(vertices: np.ndarray, path: str | Path) -> None:
    """Warn when a part's size suggests metres (or microns) instead of millimetres."""
    extent = float(np.ptp(vertices, axis=0).max()) if len(vertices) else 0.0
    lo, hi = PLAUSIBLE_EXTENT_MM
    if not lo <= extent <= hi:
        hint = " (metres or inches? pass --units m or --units in)" if extent < lo else ""
        log.warning(
            "%s: largest extent is %.4g mm; paintnet expects millimetres, so this is implausible%s",
            path,
            extent,
            hint,
        )


def choose_units(extent: float) -> str:
    """The unit ``units="auto"`` reads a part in, from its largest side in file units."""
    lo, hi = PLAUSIBLE_EXTENT_MM
    if lo <= extent <= hi or extent > hi or extent <= 0:
        return "mm"
    return "m" if extent <= AUTO_METRES_UP_TO else "in"


def to_millimetres(vertices: np.ndarray, units: str, path: str | Path) -> tuple[np.ndarray, str]:
    """``vertices`` scaled from ``units`` (``auto``: :func:`choose_units`) to mm; the unit used."""
    if units not in (*UNIT_MM, "auto"):
        raise InputError(f"unknown length unit {units!r}; use one of {(*UNIT_MM, 'auto')}", path)
    v = np.asarray(vertices, dtype=np.float64)
    extent = float(np.ptp(v, axis=0).max()) if len(v) else 0.0
    chosen = choose_units(extent) if units == "auto" else units
    factor = UNIT_MM[chosen]
    if units == "auto" and chosen != "mm":
        log.warning(
            "%s: largest side is %.4g file units, too small for millimetres: --units auto reads "
            "it in %s (%.4g mm); pass --units to choose; programs are in mm in the part's frame",
            path,
            extent,
            {"m": "metres", "in": "inches"}[chosen],
            extent * factor,
        )
    elif units == "auto":
        log.info("%s: --units auto: millimetres (largest side %.4g mm)", path, extent)
    elif chosen != "mm":
        log.info("%s: read in %s, scaled x%g to millimetres", path, chosen, factor)
    return (v * factor if factor != 1.0 else v), chosen


def load_mesh(
    path: str | Path, check_scale: bool = True, *, units: str = "mm", strict: bool = False
) -> trimesh.Trimesh:
    """Load a triangle mesh in mm without reordering vertices; validate and repair it.

    ``units``: the file's length unit (``mm``, ``cm``, ``m``, ``in``, or ``auto``); STEP files
    carry their own. ``strict``: refuse meshes :func:`repair_mesh` would have to repair. The
    returned mesh's ``metadata["paintnet"]`` records the unit read and the repair report.
    """
    import trimesh

    path = Path(path)
    if not path.is_file():
        raise InputError("mesh file not found", path)
    suffix = path.suffix.lower()
    if suffix not in MESH_SUFFIXES:
        raise InputError(f"unsupported mesh format {path.suffix!r}; use {MESH_SUFFIXES}", path)
    if suffix in STEP_SUFFIXES:
        mesh = _load_step(path)
        if units not in ("auto", "mm"):
            log.warning("%s: STEP files carry their own unit; --units %s is ignored", path, units)
        units = "step"
    else:
        try:
            mesh = trimesh.load(path, process=False, force="mesh")
        except Exception as e:  # trimesh raises many types on malformed files
            raise InputError(f"cannot read mesh ({type(e).__name__}: {e})", path) from None
    if not isinstance(mesh, trimesh.Trimesh):
        raise InputError("file holds no triangle mesh", path)
    if len(mesh.faces) == 0 and suffix not in STEP_SUFFIXES:
        raise InputError(_why_no_faces(path), path)
    validate_mesh(mesh, path)
    file_vertices = len(mesh.vertices)
    if suffix == ".stl" or is_soup(mesh.faces):
        mesh = merge_coincident_vertices(mesh)
        if len(mesh.vertices) < file_vertices:
            log.info(
                "%s: the file stores every triangle's corners apart: %d corners merged into %d "
                "vertices (per-vertex outputs follow the merged vertices, in order of first use)",
                path, file_vertices, len(mesh.vertices),
            )  # fmt: skip
    if units != "step":
        vertices, units = to_millimetres(mesh.vertices, units, path)
        if units != "mm":
            mesh = trimesh.Trimesh(vertices, np.asarray(mesh.faces), process=False)
    check = repair_mesh(mesh)
    if check.problems:
        if strict:
            raise InputError(f"{check.describe()} (--strict-mesh refuses it)", path)
        log.warning("%s: %s; %s", path, check.describe(), check.remedy())
    if check_scale:
        check_scale_mm(mesh.vertices, path)
    mesh.metadata["paintnet"] = {
        "units": units,
        "mesh_check": check,
        "file_vertices": file_vertices,
    }
    return mesh


def is_soup(faces: np.ndarray) -> bool:
    """Whether no two faces share a vertex (a triangle soup: every corner stored apart)."""
    f = np.asarray(faces)
    return len(f) > 1 and len(np.unique(f)) == f.size


def merge_coincident_vertices(mesh):  # mesh: trimesh.Trimesh -> trimesh.Trimesh
    """The mesh with bit-identical vertex positions merged, in order of first appearance.

    STL (and any triangle soup) stores each triangle's corners apart, so without this every
    face is its own body: no neighbour to agree on a winding with, no smooth vertex normals,
    and one completion patch per triangle (the issue-25 parts of 25 k-107 k faces ran out of
    memory that way).
    """
    import trimesh

    v = np.ascontiguousarray(np.asarray(mesh.vertices, dtype=np.float64) + 0.0)  # -0.0 -> 0.0
    keys = v.view(np.dtype((np.void, 24))).ravel()
    _, first, inv = np.unique(keys, return_index=True, return_inverse=True)
    if len(first) == len(v):
        return mesh
    rank = np.empty(len(first), dtype=np.int64)
    rank[np.argsort(first)] = np.arange(len(first))
    faces = rank[inv.ravel()][np.asarray(mesh.faces, dtype=np.int64)]
    return trimesh.Trimesh(v[np.sort(first)], faces, process=False)


def _load_step(path: Path):  # -> trimesh.Trimesh
    """A STEP file tessellated by OpenCASCADE (the ``cad`` extra: cascadio), in millimetres."""
    import trimesh

    try:
        import cascadio
    except ImportError:
        raise InputError(
            "reading STEP needs the cad extra: pip install 'paintnet[cad]' (cascadio)", path
        ) from None
    data = path.read_bytes()
    try:
        with _native_output() as said:
            glb = cascadio.load(
                data,
                file_type="step",
                tol_linear=STEP_TOLERANCE_MM,
                tol_angular=STEP_ANGULAR_TOLERANCE_RAD,
                tol_relative=False,
                merge_primitives=True,
            )
        if not glb:
            raise ValueError("OpenCASCADE read no shape")
        scene = trimesh.load(io.BytesIO(glb), file_type="glb", force="mesh", process=False)
    except Exception as e:
        why = f"OpenCASCADE: {said[0]}" if said else f"{type(e).__name__}: {e}"
        raise InputError(f"cannot read STEP file ({why})", path) from None
    if said:
        log.info("%s: OpenCASCADE: %s", path, said[0])
    if not isinstance(scene, trimesh.Trimesh) or not len(scene.faces):
        raise InputError("STEP file holds no solid or surface to tessellate", path)
    # glTF (what OpenCASCADE hands over) is in metres whatever unit the STEP file declares;
    # every B-rep face is tessellated on its own, so merge the shared edges back together.
    mesh = trimesh.Trimesh(
        np.asarray(scene.vertices) * 1000.0, np.asarray(scene.faces), process=False
    )
    mesh.merge_vertices(merge_tex=True, merge_norm=True)
    log.info(
        "%s: STEP tessellated at %.3g mm chord / %.3g rad: %d triangles, largest side %.4g mm",
        path, STEP_TOLERANCE_MM, STEP_ANGULAR_TOLERANCE_RAD, len(mesh.faces),
        float(np.ptp(mesh.vertices, axis=0).max()),
    )  # fmt: skip
    return mesh


def _why_no_faces(path: Path) -> str:
    """Why a mesh file read as no triangles: empty, a truncated binary STL, a point cloud."""
    import trimesh

    data = path.read_bytes()
    if not data.strip():
        return f"empty file ({len(data)} bytes): no vertices or faces"
    if path.suffix.lower() == ".stl" and len(data) >= 84:
        count = int.from_bytes(data[80:84], "little")
        binary = b"\0" in data or not data.lstrip()[:5].lower().startswith(b"solid")
        if binary and 84 + 50 * count != len(data):
            return (
                f"binary STL is truncated or corrupt: its header promises {count} triangles "
                f"({84 + 50 * count} bytes), the file has {len(data)} bytes"
            )
    try:
        loaded: Any = trimesh.load(path, process=False)  # a PointCloud when there are no faces
        points = len(np.asarray(getattr(loaded, "vertices", ())))
    except Exception:
        points = 0
    if points:
        return (
            f"file holds {points} points and no faces: a point cloud, not a surface "
            "(paintnet plans on triangle meshes)"
        )
    return "empty mesh: the file holds no vertices or faces paintnet can read"


@contextlib.contextmanager
def _native_output() -> Iterator[list[str]]:
    """Catch what native code (OpenCASCADE) prints on the process's stdout and stderr, so that a
    refused file stays one line and ``inspect --json`` stays JSON; yields a list that holds the
    text, joined into one line, once the block ends (empty when nothing was printed)."""
    said: list[str] = []
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    saved = [os.dup(1), os.dup(2)]
    try:
        with tempfile.TemporaryFile() as sink:
            os.dup2(sink.fileno(), 1)
            os.dup2(sink.fileno(), 2)
            try:
                yield said
            finally:
                os.dup2(saved[0], 1)
                os.dup2(saved[1], 2)
                sink.seek(0)
                text = sink.read().decode("utf-8", "replace")
                lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
                if lines:
                    said.append(" / ".join(lines)[:500])
    finally:
        for fd in saved:
            os.close(fd)


def validate_mesh(mesh, path: str | Path) -> None:  # mesh: trimesh.Trimesh
    """Reject empty meshes, vertices that are not x y z, non-finite vertices, bad face indices
    and degenerate-only meshes."""
    v = np.asarray(mesh.vertices)
    f = np.asarray(mesh.faces)
    if v.ndim != 2 or v.shape[1] != 3:
        width = v.shape[1] if v.ndim == 2 else 1
        raise InputError(
            f"vertices have {width} coordinate(s) each; a mesh needs 3 coordinates (x y z)", path
        )
    if len(v) == 0 or len(f) == 0:
        raise InputError(f"empty mesh ({len(v)} vertices, {len(f)} faces)", path)
    if not np.isfinite(v).all():
        raise InputError("mesh has NaN or infinite vertex coordinates", path)
    if f.min() < 0 or f.max() >= len(v):
        raise InputError("mesh faces index vertices that do not exist", path)
    if float(mesh.area) <= 0:
        raise InputError("mesh has zero surface area (all faces degenerate)", path)


def non_manifold_edges(faces: np.ndarray) -> int:
    """Number of undirected edges used by more than two faces (0 for any 2-manifold)."""
    f = np.asarray(faces, dtype=np.int64)
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    _, counts = np.unique(_row_keys(e), return_counts=True)
    return int((counts > 2).sum())


def _row_keys(rows: np.ndarray) -> np.ndarray:
    """One integer per row of small non-negative integers, equal exactly when the rows are
    (``np.unique`` on 1-D keys is many times faster than with ``axis=0``)."""
    rows = np.asarray(rows, dtype=np.int64)
    base = int(rows.max()) + 1 if rows.size else 1
    if base ** rows.shape[1] >= 2**63:  # too many vertices to pack: compare rows as bytes
        return np.ascontiguousarray(rows).view(np.dtype((np.void, 8 * rows.shape[1]))).ravel()
    key = np.zeros(len(rows), dtype=np.int64)
    for j in range(rows.shape[1]):
        key = key * base + rows[:, j]
    return key


@dataclass(frozen=True)
class MeshCheck:
    """What :func:`repair_mesh` found (counts in the file's mesh) and did."""

    non_manifold_edges: int = 0
    duplicate_faces: int = 0
    degenerate_faces: int = 0
    inconsistent_edges: int = 0
    """Edges between two faces that run the same way in both (the faces disagree on winding)."""
    flipped_faces: int = 0
    bodies: int = 1

    @property
    def problems(self) -> list[str]:
        out = []
        if self.non_manifold_edges:
            out.append(f"{self.non_manifold_edges} edge(s) shared by more than two faces")
        if self.duplicate_faces:
            out.append(f"{self.duplicate_faces} duplicate face(s)")
        if self.degenerate_faces:
            out.append(f"{self.degenerate_faces} zero-area face(s)")
        if self.inconsistent_edges:
            out.append(f"{self.inconsistent_edges} edge(s) between faces of opposite winding")
        return out

    @property
    def two_sided(self) -> bool:
        """Whether face orientation cannot be trusted, so both sides of each face count."""
        return bool(self.non_manifold_edges or self.inconsistent_edges)

    def describe(self) -> str:
        what = "non-manifold mesh" if self.two_sided else "mesh with bad faces"
        return f"{what}: " + ", ".join(self.problems)

    def remedy(self) -> str:
        did = []
        if self.duplicate_faces or self.degenerate_faces:
            did.append("dropped the duplicate and zero-area faces")
        if self.flipped_faces:
            did.append(f"re-wound {self.flipped_faces} face(s) to agree with their neighbours")
        if self.two_sided:
            did.append("paints and simulates both sides of every face")
        return "paintnet " + ", ".join(did or ["uses it as it is"]) + " (--strict-mesh refuses it)"


def repair_mesh(mesh) -> MeshCheck:  # mesh: trimesh.Trimesh, changed in place
    """Make a real-world mesh usable for painting, keeping every vertex in file order.

    Drops zero-area and duplicate faces (same three vertices, either winding), re-winds faces so
    neighbours agree and turns each closed body outward (signed volume > 0). Non-manifold edges
    are left as they are: painting needs surfaces and normals, not a manifold.
    """
    v = np.asarray(mesh.vertices, dtype=np.float64)
    f = np.asarray(mesh.faces, dtype=np.int64)
    tri = v[f]
    double_area = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    scale = float(np.ptp(v, axis=0).max()) if len(v) else 1.0
    degenerate = (
        (double_area <= 1e-12 * scale**2)
        | (f[:, 0] == f[:, 1])
        | (f[:, 1] == f[:, 2])
        | (f[:, 0] == f[:, 2])
    )
    _, first = np.unique(_row_keys(np.sort(f, axis=1)), return_index=True)
    unique = np.zeros(len(f), dtype=bool)
    unique[first] = True
    duplicate = ~unique & ~degenerate
    keep = unique & ~degenerate
    f = f[keep]
    a, b, same, interior, non_manifold = _manifold_pairs(f)  # winding-independent but `same`
    flip, inconsistent, labels = _orientation(len(f), a, b, same, double_area[keep])
    f = np.where(flip[:, None], f[:, ::-1], f)
    flipped = int(flip.sum())
    outward = _outward_flips(v, f, labels, interior)
    f = np.where(outward[:, None], f[:, ::-1], f)
    if not keep.all() or flip.any() or outward.any():
        mesh.faces = f
    return MeshCheck(
        non_manifold_edges=non_manifold,
        duplicate_faces=int(duplicate.sum()),
        degenerate_faces=int(degenerate.sum()),
        inconsistent_edges=inconsistent,
        flipped_faces=flipped,
        bodies=int(labels.max()) + 1 if len(labels) else 0,
    )


def _manifold_pairs(f: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """Face pairs across each edge shared by exactly two faces, whether they run the same way,
    per face edge whether it is such an interior edge, and the count of non-manifold edges."""
    e = f[:, [[0, 1], [1, 2], [2, 0]]].reshape(-1, 2)
    _, inv, counts = np.unique(
        _row_keys(np.sort(e, axis=1)), return_inverse=True, return_counts=True
    )
    inv = inv.reshape(-1)
    interior = counts[inv] == 2
    idx = np.flatnonzero(interior)
    pairs = idx[np.argsort(inv[idx], kind="stable")].reshape(-1, 2)
    same = e[pairs[:, 0], 0] == e[pairs[:, 1], 0]
    non_manifold = int((counts > 2).sum())
    return pairs[:, 0] // 3, pairs[:, 1] // 3, same, interior.reshape(-1, 3), non_manifold


def _orientation(
    n: int, a: np.ndarray, b: np.ndarray, same: np.ndarray, weights: np.ndarray
) -> tuple[np.ndarray, int, np.ndarray]:
    """Which of ``n`` faces to flip so that neighbours agree, the count of disagreeing edges,
    and the body (connected component over shared edges) of each face.

    One breadth-first tree spans every body at once (a virtual root joined to one face per
    body), and each tree edge's parity is looked up in the sorted edge keys: no per-body loop
    (a scan has thousands of loose fragments) and no sparse fancy indexing, whose return type
    changed across scipy versions (1.17 returns a sparse array for a one-face body). A body's
    faces are then flipped so that the larger share of its area (``weights``) keeps its winding.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import breadth_first_order, connected_components

    inconsistent = int(same.sum())
    key = np.minimum(a, b) * (n + 1) + np.maximum(a, b)
    key, first = np.unique(key, return_index=True)  # two faces sharing two edges: count once
    a, b, same = a[first], b[first], same[first]
    ones = np.ones(len(a), dtype=np.int8)
    graph = coo_matrix((ones, (a, b)), shape=(n, n)).tocsr()
    n_bodies, labels = connected_components(graph, directed=False)
    if inconsistent == 0:
        return np.zeros(n, dtype=bool), 0, labels
    roots = np.unique(labels, return_index=True)[1]
    rows = np.concatenate([a, np.full(len(roots), n)])
    cols = np.concatenate([b, roots])
    tree = coo_matrix((np.ones(len(rows), np.int8), (rows, cols)), shape=(n + 1, n + 1)).tocsr()
    order, pred = breadth_first_order(tree, n, directed=False)
    child = order[1:]
    parent = np.asarray(pred, dtype=np.int64)[:n].copy()
    parent[roots] = roots
    parity = np.zeros(n, dtype=bool)  # True: winds the other way from its tree parent
    inner = child[parent[child] != child]
    k = np.minimum(inner, parent[inner]) * (n + 1) + np.maximum(inner, parent[inner])
    parity[inner] = same[np.searchsorted(key, k)]
    # flip = xor of the parities on the way up to the root: pointer jumping, log(depth) steps
    acc, up = parity.copy(), parent.copy()
    while not np.array_equal(up, up[up]):
        acc = acc ^ acc[up]
        up = up[up]
    flipped_area = np.bincount(labels, weights=weights * acc, minlength=n_bodies)
    total_area = np.bincount(labels, weights=weights, minlength=n_bodies)
    acc ^= (flipped_area > 0.5 * total_area)[labels]  # keep the majority's winding
    return acc, inconsistent, labels


def _outward_flips(
    v: np.ndarray, f: np.ndarray, labels: np.ndarray, interior: np.ndarray
) -> np.ndarray:
    """Faces of closed bodies (every edge interior) whose signed volume is negative."""
    closed_face = interior.all(axis=1)
    body_open = np.zeros(labels.max() + 1, dtype=bool)
    np.logical_or.at(body_open, labels, ~closed_face)
    tri = v[f]
    vol = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])) / 6.0
    body_vol = np.bincount(labels, weights=vol, minlength=len(body_open))
    inverted = ~body_open & (body_vol < 0)
    return inverted[labels]


def mesh_report(mesh) -> dict[str, object]:
    """Counts and topology flags of a mesh, for ``inspect`` and validation messages."""
    v = np.asarray(mesh.vertices)
    return {
        "vertices": len(v),
        "faces": len(mesh.faces),
        "watertight": bool(mesh.is_watertight),
        "area_mm2": float(mesh.area),
        "bbox_min_mm": v.min(axis=0).tolist(),
        "bbox_max_mm": v.max(axis=0).tolist(),
    }


def load_point_cloud(
    path: str | Path, check_scale: bool = True, *, units: str = "mm"
) -> np.ndarray:
    """Load a scanned part as ``(N, 3)`` float64 points in mm (PLY, XYZ/TXT, NPY).

    ``units``: the file's length unit, or ``auto`` (see :func:`to_millimetres`)."""
    path = Path(path)
    if not path.is_file():
        raise InputError("point cloud file not found", path)
    suffix = path.suffix.lower()
    try:
        if suffix == ".npy":
            pts = np.load(path, allow_pickle=False)
        elif suffix in (".xyz", ".txt"):
            pts = np.loadtxt(path, ndmin=2, delimiter=None, usecols=(0, 1, 2))
        elif suffix == ".ply":
            import trimesh

            obj: Any = trimesh.load(path, process=False)
            pts = np.asarray(obj.vertices)
        else:
            raise InputError(f"unsupported point cloud format {suffix!r}", path)
    except InputError:
        raise
    except Exception as e:
        raise InputError(f"cannot read point cloud ({type(e).__name__}: {e})", path) from None
    pts = np.asarray(pts, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] < 3:
        raise InputError(f"expected an (N, 3) array of points, got shape {pts.shape}", path)
    pts = pts[:, :3]
    if len(pts) == 0:
        raise InputError("point cloud is empty", path)
    if not np.isfinite(pts).all():
        raise InputError("point cloud has NaN or infinite coordinates", path)
    pts, _ = to_millimetres(pts, units, path)
    if check_scale:
        check_scale_mm(pts, path)
    return pts
