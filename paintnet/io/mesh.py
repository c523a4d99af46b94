"""Loading parts: triangle meshes (OBJ, PLY, STL) and scanned point clouds (PLY, XYZ, NPY).

Meshes are loaded with ``process=False`` so the vertex order is the file's, which is what the
per-vertex outputs (film thickness, ...) refer to. Every problem is an :class:`InputError`.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import numpy as np

from paintnet.errors import InputError

log = logging.getLogger(__name__)

MESH_SUFFIXES = (".obj", ".ply", ".stl")
CLOUD_SUFFIXES = (".ply", ".xyz", ".npy", ".txt")

PLAUSIBLE_EXTENT_MM = (20.0, 20000.0)
"""A part whose largest bounding-box side is outside this range is probably not in mm."""


def check_scale_mm(vertices: np.ndarray, path: str | Path) -> None:
    """Warn when a part's size suggests metres (or microns) instead of millimetres."""
    extent = float(np.ptp(vertices, axis=0).max()) if len(vertices) else 0.0
    lo, hi = PLAUSIBLE_EXTENT_MM
    if not lo <= extent <= hi:
        hint = " (metres? multiply by 1000)" if extent < lo else ""
        log.warning(
            "%s: largest extent is %.4g; paintnet expects millimetres, so this is implausible%s",
            path,
            extent,
            hint,
        )


def load_mesh(path: str | Path, check_scale: bool = True):  # -> trimesh.Trimesh
    """Load a triangle mesh in mm without reordering vertices; validate it."""
    import trimesh

    path = Path(path)
    if not path.is_file():
        raise InputError("mesh file not found", path)
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise InputError(f"unsupported mesh format {path.suffix!r}; use {MESH_SUFFIXES}", path)
    try:
        mesh = trimesh.load(path, process=False, force="mesh")
    except Exception as e:  # trimesh raises many types on malformed files
        raise InputError(f"cannot read mesh ({type(e).__name__}: {e})", path) from None
    if not isinstance(mesh, trimesh.Trimesh):
        raise InputError("file holds no triangle mesh", path)
    validate_mesh(mesh, path)
    if check_scale:
        check_scale_mm(mesh.vertices, path)
    return mesh


def validate_mesh(mesh, path: str | Path) -> None:  # mesh: trimesh.Trimesh
    """Reject empty meshes, non-finite vertices, bad face indices and degenerate-only meshes."""
    v = np.asarray(mesh.vertices)
    f = np.asarray(mesh.faces)
    if len(v) == 0 or len(f) == 0:
        raise InputError(f"empty mesh ({len(v)} vertices, {len(f)} faces)", path)
    if not np.isfinite(v).all():
        raise InputError("mesh has NaN or infinite vertex coordinates", path)
    if f.min() < 0 or f.max() >= len(v):
        raise InputError("mesh faces index vertices that do not exist", path)
    if float(mesh.area) <= 0:
        raise InputError("mesh has zero surface area (all faces degenerate)", path)
    shared = non_manifold_edges(f)
    if shared and os.environ.get("PAINTNET_ALLOW_NON_MANIFOLD") != "1":
        raise InputError(
            f"non-manifold mesh: {shared} edge(s) shared by more than two faces "
            "(repair it, or set PAINTNET_ALLOW_NON_MANIFOLD=1 to use it anyway)",
            path,
        )


def non_manifold_edges(faces: np.ndarray) -> int:
    """Number of undirected edges used by more than two faces (0 for any 2-manifold)."""
    f = np.asarray(faces, dtype=np.int64)
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    return int((counts > 2).sum())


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


def load_point_cloud(path: str | Path, check_scale: bool = True) -> np.ndarray:
    """Load a scanned part as ``(N, 3)`` float64 points in mm (PLY, XYZ/TXT, NPY)."""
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

            obj = trimesh.load(path, process=False)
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
    if check_scale:
        check_scale_mm(pts, path)
    return pts
