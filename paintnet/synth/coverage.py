"""How much of a part's paintable surface its expert program paints, with the open simulator.

*Paintable* surface: the simulator's own notion (:mod:`paintnet.sim.paintable`): the
evaluation vertices whose outward-normal segment of length ``standoff_mm`` does not hit the
part. A vertex is *covered* when its film reaches the simulator's default threshold
``SprayParams.target_film_um``.
"""

from __future__ import annotations

from typing import Any

from paintnet.program import Program
from paintnet.sim.paintable import paintable_mask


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
