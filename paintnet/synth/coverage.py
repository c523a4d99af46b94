"""How much of a part's paintable surface its expert program paints, with the open simulator.

*Paintable* surface: the evaluation vertices (the part subdivided by the simulator) from which
a gun could paint at standoff, i.e. whose outward-normal segment of length ``standoff_mm``
(120 mm, starting 1 mm off the surface) does not hit the part. That excludes nothing on
a convex box, but excludes surfaces facing each other closer than the standoff (a slot a gun
cannot face into); the open sides, the cells reached through a shelf's front, the reveals of a
window and the inside of a bin are all paintable. A vertex is *covered* when its film reaches
the simulator's default threshold ``SprayParams.target_film_um``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from paintnet.program import Program


def paintable_mask(surface: Any, standoff_mm: float, offset_mm: float = 1.0) -> np.ndarray:
    """``(V,)`` bool over the simulator's evaluation vertices (see the module docstring)."""
    origins = surface.vertices + offset_mm * surface.normals
    lengths = np.full(len(origins), standoff_mm - offset_mm)
    hit = surface.occluder.blocked(origins, surface.normals, lengths)
    return ~np.asarray(hit, dtype=bool)


def expert_coverage(mesh: Any, program: Program, params: Any = None) -> dict[str, float]:
    """Simulate ``program`` on ``mesh``; area-weighted coverage of the paintable surface."""
    from paintnet.sim import SprayParams, simulate_part

    params = params or SprayParams()
    res = simulate_part(mesh, program, params=params)
    surf = res.surface
    paintable = paintable_mask(surf, params.standoff_mm)
    a = surf.vertex_areas
    covered = paintable & (res.film_um >= params.target_film_um)
    return {
        "coverage_percent": 100.0 * float(a[covered].sum() / a[paintable].sum()),
        "paintable_area_percent": 100.0 * float(a[paintable].sum() / a.sum()),
        "threshold_um": float(params.target_film_um),
        "mean_film_um": float(res.metrics["mean_film_um"]),
    }
