"""Coverage metrics: PaintNet's paint coverage (PC) and absolute film metrics.

PC (paper §V). Per part: ``thr`` = the ``percentile``-th (10th) percentile of the
*non-zero* reference film; the covered reference set is the points with reference film ≥ thr; PC
is the share of that set whose predicted film is also ≥ thr. It is relative to the expert and
independent of the flux scale. ``pc_percent`` counts vertices as the paper does;
``pc_area_percent`` weighs vertices by their area and takes the threshold as an area-weighted
percentile, so it does not depend on how the surface is triangulated; ``pc_face_percent`` is
MaskPlanner's per-face variant (face film = mean of its corners, faces counted).

Absolute metrics (no reference needed), all area-weighted over the evaluation surface:

* ``painted_area_percent``: area share with any film (> ``ZERO_UM``);
* ``area_above_target_percent``: area share with film ≥ ``target_film_um``;
* ``mean_film_um``: mean film over the *painted* area; ``mean_film_all_um`` over the whole part;
* ``film_cv``: coefficient of variation (std / mean) of the film over the painted area;
* ``overspray_percent``: share of the emitted paint that lands on no surface point — missing the
  part, hitting only back faces, or flying beyond ``reach_mm`` — estimated as
  ``1 - Σ film·area / emitted`` (flux conservation makes the deposited volume equal the emitted
  volume for a part that catches the whole spray; the surface quadrature leaves an error of
  about a percent, so the value is clipped to [0, 100]).
"""

from __future__ import annotations

import math

import numpy as np

ZERO_UM = 1e-8
"""Film at or below this counts as zero (as ``np.isclose(t, 0)`` in the authors' PC script)."""


def weighted_percentile(values: np.ndarray, weights: np.ndarray, q: float) -> float:
    """Smallest value whose cumulative weight share reaches ``q`` % (inverted CDF)."""
    order = np.argsort(values, kind="stable")
    v, w = values[order], weights[order]
    cum = np.cumsum(w)
    if cum[-1] <= 0:
        return float(np.percentile(values, q))
    k = int(np.searchsorted(cum, q / 100.0 * cum[-1], side="left"))
    return float(v[min(k, len(v) - 1)])


def face_pc_percent(
    pred_um: np.ndarray, ref_um: np.ndarray, faces: np.ndarray, percentile: float = 10.0
) -> float:
    """PC per face as MaskPlanner's script computes it: face film = mean of its 3 corners."""
    return paint_coverage(
        np.asarray(pred_um)[faces].mean(axis=1), np.asarray(ref_um)[faces].mean(axis=1),
        percentile=percentile,
    )["pc_percent"]  # fmt: skip


def paint_coverage(
    pred_um: np.ndarray,
    ref_um: np.ndarray,
    vertex_areas: np.ndarray | None = None,
    percentile: float = 10.0,
    faces: np.ndarray | None = None,
) -> dict[str, float]:
    """PC of a predicted film against a reference film on the same vertices.

    Returns ``pc_percent``, ``pc_area_percent`` (only with ``vertex_areas``), ``pc_face_percent``
    (only with ``faces``: per face, as MaskPlanner), the thresholds and the size of the covered
    reference set. NaN when the reference deposits nothing.
    """
    pred = np.asarray(pred_um, dtype=np.float64)
    ref = np.asarray(ref_um, dtype=np.float64)
    if pred.shape != ref.shape:
        raise ValueError(f"film shapes differ: {pred.shape} vs {ref.shape}")
    nz = ref > ZERO_UM
    out: dict[str, float] = {
        "pc_percent": math.nan,
        "pc_threshold_um": math.nan,
        "pc_covered_vertices": 0,
    }
    if vertex_areas is not None:
        out.update(pc_area_percent=math.nan, pc_area_threshold_um=math.nan)
    if faces is not None:
        out["pc_face_percent"] = face_pc_percent(pred, ref, faces, percentile)
    if not nz.any():
        return out
    thr = float(np.percentile(ref[nz], percentile))
    covered = nz & (ref >= thr)
    out["pc_threshold_um"] = thr
    out["pc_covered_vertices"] = int(covered.sum())
    out["pc_percent"] = 100.0 * float(np.mean(pred[covered] >= thr))
    if vertex_areas is not None:
        a = np.asarray(vertex_areas, dtype=np.float64)
        thr_a = weighted_percentile(ref[nz], a[nz], percentile)
        cov_a = nz & (ref >= thr_a)
        den = a[cov_a].sum()
        out["pc_area_threshold_um"] = thr_a
        out["pc_area_percent"] = (
            100.0 * float(a[cov_a & (pred >= thr_a)].sum() / den) if den > 0 else math.nan
        )
    return out


def _painted_mean_cv(t: np.ndarray, a: np.ndarray) -> tuple[float, float]:
    """Area-weighted mean and std / mean of the film over the painted (``> ZERO_UM``) vertices;
    NaN where nothing is painted."""
    painted = t > ZERO_UM
    ap = a[painted].sum()
    if not ap > 0:
        return math.nan, math.nan
    mean = float((t[painted] * a[painted]).sum() / ap)
    var = float((a[painted] * (t[painted] - mean) ** 2).sum() / ap)
    return mean, (math.sqrt(var) / mean if mean > 0 else math.nan)


def film_cv(film_um: np.ndarray, vertex_areas: np.ndarray) -> float:
    """The ``film_cv`` of :func:`film_metrics` alone (the plan's levelling minimises it)."""
    t = np.asarray(film_um, dtype=np.float64)
    return _painted_mean_cv(t, np.asarray(vertex_areas, dtype=np.float64))[1]


def film_metrics(
    film_um: np.ndarray,
    vertex_areas: np.ndarray,
    emitted_um_mm2: float,
    target_film_um: float,
) -> dict[str, float]:
    """Absolute film metrics (module docstring); NaN where undefined (nothing painted)."""
    t = np.asarray(film_um, dtype=np.float64)
    a = np.asarray(vertex_areas, dtype=np.float64)
    total = a.sum()
    painted = t > ZERO_UM
    ap = a[painted].sum()
    deposited = float((t * a).sum())
    mean, cv = _painted_mean_cv(t, a)
    over = (
        100.0 * min(1.0, max(0.0, 1.0 - deposited / emitted_um_mm2))
        if emitted_um_mm2 > 0
        else math.nan
    )
    return {
        "mean_film_um": mean,
        "mean_film_all_um": deposited / total if total > 0 else math.nan,
        "max_film_um": float(t.max()) if len(t) else math.nan,
        "film_cv": cv,
        "painted_area_percent": 100.0 * ap / total if total > 0 else math.nan,
        "area_above_target_percent": 100.0 * float(a[t >= target_film_um].sum() / total)
        if total > 0
        else math.nan,
        "target_film_um": float(target_film_um),
        "overspray_percent": over,
        "deposited_um_mm2": deposited,
        "emitted_um_mm2": float(emitted_um_mm2),
    }
