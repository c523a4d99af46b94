"""Where the film cannot be even: painted surface that no gun can face (``plan.json`` → ``uneven``).

A vertex is *paintable* when a gun fits at standoff along its normal (:mod:`paintnet.sim.paintable`);
the plan holds only paintable vertices to the target. The rest still catch paint sprayed at
their neighbours — the inner walls of a pocket narrower than twice the standoff, the facing
sides of a slot — and ``film_cv`` counts them (it is taken over the painted area), so their film,
set by the passes on the faces around them, is part of the film's unevenness that no speed or
pass can level. On a 100 × 70 × 25 mm pocket with 5 mm walls its inner walls are 12 % of the
painted area at 0.63 × the plan's mean film (docs/PLANNING.md, "Thin and small features").

Each such region (unpaintable, painted, grouped by facing and edge connectivity as the plan's
concave-edge patches are) is listed with its area, film range and the share of the film's
variance about the painted mean it carries, so ``film_cv`` can be read with it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from paintnet.sim.coverage import ZERO_UM

REASON_UNPAINTABLE = (
    "not paintable: another surface lies within the standoff along its normal, so no gun faces "
    "it; its film is the overspray of the passes on the faces around it"
)

MIN_AREA_PERCENT = 0.5
"""Regions smaller than this share of the part's area are counted in the totals, not listed."""


def uneven_regions(
    surface: Any,
    film_um: np.ndarray,
    paintable: np.ndarray,
    axes: np.ndarray,
    min_area_percent: float = MIN_AREA_PERCENT,
) -> dict[str, Any]:
    """``{"regions": [...], "area_percent", "variance_share"}``: the painted, unpaintable
    regions of ``film_um`` (module docstring), largest first; ``area_percent`` and
    ``variance_share`` cover all of them, listed or not."""
    from paintnet.plan.passes import vertex_patches

    film = np.asarray(film_um, dtype=np.float64)
    a = np.asarray(surface.vertex_areas, dtype=np.float64)
    painted = film > ZERO_UM
    total, ap = float(a.sum()), float(a[painted].sum())
    out: dict[str, Any] = {"regions": [], "area_percent": 0.0, "variance_share": 0.0}
    mask = painted & ~np.asarray(paintable, dtype=bool)
    if not mask.any() or ap <= 0:
        return out
    mean = float((a[painted] * film[painted]).sum()) / ap
    dev = a * (film - mean) ** 2
    var_total = float(dev[painted].sum())
    share = (lambda idx: float(dev[idx].sum()) / var_total) if var_total > 0 else (lambda idx: 0.0)
    out["area_percent"] = 100.0 * float(a[mask].sum()) / total
    out["variance_share"] = share(mask)
    regions = []
    for idx in vertex_patches(surface, mask, axes):
        area = float(a[idx].sum())
        if 100.0 * area / total < min_area_percent:
            continue
        f, w = film[idx], a[idx]
        n = (surface.normals[idx] * w[:, None]).sum(axis=0)
        regions.append(
            {
                "reason": REASON_UNPAINTABLE,
                "area_mm2": area,
                "area_percent": 100.0 * area / total,
                "film_min_um": float(f.min()),
                "film_mean_um": float((f * w).sum() / w.sum()),
                "film_max_um": float(f.max()),
                "film_mean_to_painted_mean": float((f * w).sum() / w.sum()) / mean,
                "variance_share": share(idx),
                "centroid_mm": (
                    (surface.vertices[idx] * w[:, None]).sum(axis=0) / w.sum()
                ).tolist(),
                "normal": (n / max(float(np.linalg.norm(n)), 1e-12)).tolist(),
                "vertices": int(len(idx)),
            }
        )
    out["regions"] = sorted(regions, key=lambda r: -r["area_mm2"])
    return out
