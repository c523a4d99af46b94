"""The *paintable* surface: where a gun can stand at standoff along the outward normal.

An evaluation vertex is paintable when the segment along its outward normal from 1 mm off the
surface to the standoff distance (120 mm) hits no part of the mesh. That excludes nothing on a
convex box, but excludes surfaces facing each other closer than the standoff (a slot the gun
cannot face into); the open sides, the cells reached through a shelf's front, the reveals of a
window and the inside of a bin are all paintable. It is the simulator's own notion of the area a
program should cover, so every planner is scored against the same surface.
"""

from __future__ import annotations

from typing import Any

import numpy as np

OFFSET_MM = 1.0
"""The normal segment starts this far off the surface, so a vertex's own faces never block it."""


def paintable_mask(surface: Any, standoff_mm: float, offset_mm: float = OFFSET_MM) -> np.ndarray:
    """``(V,)`` bool over a :class:`~paintnet.sim.surface.Surface`'s evaluation vertices.

    Vertices with a zero normal (only degenerate faces around them) are never paintable.
    """
    normals = np.asarray(surface.normals, dtype=np.float64)
    ok = np.linalg.norm(normals, axis=1) > 0.5
    origins = surface.vertices + offset_mm * normals
    lengths = np.where(ok, standoff_mm - offset_mm, 0.0)
    hit = np.asarray(surface.occluder.blocked(origins, normals, lengths), dtype=bool)
    return ok & ~hit


def paintable_metrics(
    film_um: np.ndarray, vertex_areas: np.ndarray, paintable: np.ndarray, target_film_um: float
) -> dict[str, float]:
    """``paintable_area_percent`` (share of the part's area), ``paintable_above_target_percent``
    (share of the paintable area whose film reaches ``target_film_um``) and
    ``paintable_film_cv`` (std / mean of the film over the paintable area, bare vertices at 0);
    NaN when undefined.

    ``film_cv`` counts each program's own painted area, paintable or not, so two programs on
    one part are scored on different vertices (the raster leaves 2.5 % of a 3 mm tray bare and
    paints a pocket's unpaintable inner walls at a third of its mean); ``paintable_film_cv`` is
    the same vertex set for every program (docs/PLANNING.md, "Thin and small features")."""
    a = np.asarray(vertex_areas, dtype=np.float64)
    t = np.asarray(film_um, dtype=np.float64)
    total, ap = float(a.sum()), float(a[paintable].sum())
    above = paintable & (t >= target_film_um)
    cv = float("nan")
    if ap > 0:
        mean = float((a[paintable] * t[paintable]).sum()) / ap
        var = float((a[paintable] * (t[paintable] - mean) ** 2).sum()) / ap
        cv = float(np.sqrt(var)) / mean if mean > 0 else float("nan")
    return {
        "paintable_area_percent": 100.0 * ap / total if total > 0 else float("nan"),
        "paintable_above_target_percent": 100.0 * float(a[above].sum()) / ap
        if ap > 0
        else float("nan"),
        "paintable_film_cv": cv,
    }
