"""Keep-out zones: surface that must stay unpainted (mating faces, threads, sensors).

A keep-out file is JSON::

    {"boxes": [{"min": [x, y, z], "max": [x, y, z]}, ...],   # mm, part frame, axis-aligned
     "faces": [12, 13, 14, ...]}                               # face indices of the mesh file

with at least one box or face. No pass aims at a deposit point inside a box or on a listed face,
completion prices the paint its strokes lay there, and the plan reports how much still lands
there (the spray cone is wide, so the neighbourhood's paint reaches a zone's rim).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from paintnet.errors import InputError

ON_FACE_MM = 1e-3
"""A point this close to a keep-out face (of the mesh file) lies on it."""


@dataclass(frozen=True)
class KeepOut:
    boxes: np.ndarray
    """``(B, 2, 3)`` min and max corners, mm."""
    faces: np.ndarray
    """``(F,)`` face indices of the mesh file."""

    @property
    def empty(self) -> bool:
        return len(self.boxes) == 0 and len(self.faces) == 0

    def in_boxes(self, points: np.ndarray) -> np.ndarray:
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        out = np.zeros(len(p), dtype=bool)
        for lo, hi in self.boxes:
            out |= np.all((p >= lo) & (p <= hi), axis=1)
        return out

    def vertex_mask(self, surface, mesh) -> np.ndarray:
        """``(V,)`` bool over evaluation vertices: inside a box or on a keep-out face."""
        mask = self.in_boxes(surface.vertices)
        if len(self.faces):
            mask |= on_faces(surface.vertices, mesh, self.faces)
        return mask

    def forbidden(self, mesh):
        """``points -> bool``: deposit points no pass may aim at."""

        def f(points: np.ndarray) -> np.ndarray:
            m = self.in_boxes(points)
            if len(self.faces):
                m |= on_faces(points, mesh, self.faces, tol_mm=5.0)
            return m

        return f


def on_faces(points: np.ndarray, mesh, faces: np.ndarray, tol_mm: float = ON_FACE_MM) -> np.ndarray:
    """``(n,)`` bool: each point lies within ``tol_mm`` of one of the mesh's ``faces``."""
    import trimesh

    sub = trimesh.Trimesh(np.asarray(mesh.vertices), np.asarray(mesh.faces)[faces], process=False)
    _, dist, _ = trimesh.proximity.closest_point(sub, np.asarray(points, dtype=np.float64))
    return np.asarray(dist) <= tol_mm


def load_keepout(path: str | Path, num_faces: int) -> KeepOut:
    """Read and check a keep-out file (module docstring); one-line errors."""
    p = Path(path)
    try:
        d = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError("keep-out file not found", p) from None
    except (OSError, ValueError) as e:
        raise InputError(f"cannot read keep-out zones ({e})", p) from None
    if not isinstance(d, dict):
        raise InputError('keep-out file must be a JSON object with "boxes" and/or "faces"', p)
    unknown = sorted(set(d) - {"boxes", "faces"})
    if unknown:
        raise InputError(f"unknown keep-out keys {unknown}; use 'boxes' and 'faces'", p)
    boxes = []
    for k, b in enumerate(d.get("boxes") or []):
        try:
            lo = np.asarray(b["min"], dtype=np.float64)
            hi = np.asarray(b["max"], dtype=np.float64)
        except (KeyError, TypeError, ValueError):
            raise InputError(
                f"keep-out box {k} needs numeric 'min' and 'max' [x, y, z]", p
            ) from None
        if (
            lo.shape != (3,)
            or hi.shape != (3,)
            or not (np.isfinite(lo).all() and np.isfinite(hi).all())
        ):
            raise InputError(f"keep-out box {k}: 'min' and 'max' must be 3 finite numbers", p)
        if np.any(hi < lo):
            raise InputError(f"keep-out box {k}: 'max' is below 'min'", p)
        boxes.append(np.stack([lo, hi]))
    try:
        faces = np.asarray(d.get("faces") or [], dtype=np.int64).reshape(-1)
    except (TypeError, ValueError):
        raise InputError("keep-out 'faces' must be a list of face indices", p) from None
    if len(faces) and (faces.min() < 0 or faces.max() >= num_faces):
        raise InputError(f"keep-out face index out of range (the mesh has {num_faces} faces)", p)
    ko = KeepOut(np.array(boxes).reshape(-1, 2, 3), np.unique(faces))
    if ko.empty:
        raise InputError("keep-out file lists no boxes and no faces", p)
    return ko
