"""How long a predicted program sprays: the expert's spray time as a function of part area.

A predicted program has no time of its own; under per-pose timing each pose stands for a fixed
share of the spraying. Giving every pose the train split's *mean* seconds per pose makes every
predicted program spray the same time whatever the part's size, while the experts spray longer
on larger parts — the big parts' film starves. On the generated data the expert's spray time T
grows with the part's surface area A as a power law ``T = r · A₀ · (A / A₀)^p`` (A₀ = 1 m²; p ≈
0.92 on cuboids, 0.74 on the ``mixed`` + four-category set, whose small parts are sprayed
longer per area; docs/TRAINING.md, "Timing of predicted programs"). A run fits ``r``
(``spray_s_per_mm2``: seconds per mm² at 1 m²) and ``p`` (``spray_area_exponent``) on its
train split by least squares in log space — the per-part *relative* error, which is what a
film's coverage depends on — and a predicted pose on a part of area ``A`` gets ``T(A) / n``
seconds, ``n`` being the gun-on intervals of the model's output: the program sprays ``T(A)``.
Runs from before the exponent existed have ``p`` None, read as 1 (``T = r · A``).

The area is the mesh's (:func:`part_area_mm2`). A point cloud carries no area, and none is
guessed: its prediction keeps the train split's mean seconds per pose, with a warning.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from paintnet.program import Timing


def part_area_mm2(mesh: Any) -> float:
    """The part's surface area in mm² (every face of the mesh, as loaded by paintnet)."""
    return float(mesh.area)


def expert_spray_time_s(stroke_index: np.ndarray, dt_s: float) -> float:
    """Gun-on seconds of a recorded program: ``dt_s`` per pose interval inside a stroke."""
    si = np.asarray(stroke_index)
    return float(dt_s * np.count_nonzero(si[1:] == si[:-1]))


REF_AREA_MM2 = 1e6
"""A₀: the area (1 m²) at which ``spray_s_per_mm2`` is the spray seconds per mm² exactly."""


def spray_time_for_area(
    spray_s_per_mm2: float, area_exponent: float | None, area_mm2: float
) -> float:
    """``T(A) = r · A₀ · (A / A₀)^p`` seconds (``p`` None: 1, proportional to the area)."""
    p = 1.0 if area_exponent is None else float(area_exponent)
    return float(spray_s_per_mm2 * REF_AREA_MM2 * (area_mm2 / REF_AREA_MM2) ** p)


def item_spray_time_s(item: dict[str, Any]) -> float | None:
    """The expert's spray seconds of a preprocessed item: its seconds per resampled pose times
    its resampled gun-on intervals (the same value as :func:`expert_spray_time_s` on the
    recorded program). None when the item has no such time."""
    spp = float(item.get("seconds_per_pose", np.nan))
    if not np.isfinite(spp):
        return None
    si = np.asarray(item["pose_stroke"])
    return spp * int(np.count_nonzero(si[1:] == si[:-1]))


@dataclass(frozen=True)
class SprayRateFit:
    """``T = r · A₀ · (A / A₀)^p`` fitted to parts, and how well it describes them."""

    spray_s_per_mm2: float
    """``r``: spray seconds per mm² of a part of A₀ = 1 m²."""
    area_exponent: float
    """``p`` (1: spray time proportional to the area)."""
    parts: int
    r2: float
    """Coefficient of determination of ``log T`` on ``log A`` over the parts."""
    ratio_p5: float
    """5th percentile of the parts' ``T / T(A)`` (1: the fit is exact for the part)."""
    ratio_p50: float
    ratio_p95: float

    def describe(self) -> str:
        """One line for logs."""
        return (
            f"{self.spray_s_per_mm2 * REF_AREA_MM2:.3g} s × (area / m²)^{self.area_exponent:.3f} "
            f"(fitted on {self.parts} train parts, R² {self.r2:.3f} in log space; a part's spray "
            f"time / the fit's: median {self.ratio_p50:.2f}, 5–95 % {self.ratio_p5:.2f}–"
            f"{self.ratio_p95:.2f})"
        )


def fit_spray_rate(spray_times_s: Sequence[float], areas_mm2: Sequence[float]) -> SprayRateFit:
    """``T = r · A₀ · (A / A₀)^p`` by least squares of ``log T`` on ``log A`` over the parts
    with a positive time and area (each part's relative error counts alike). With fewer than
    two distinct areas ``p`` is 1 and ``r = Σ T / Σ A``; ``ValueError`` when no part is left."""
    t = np.asarray(spray_times_s, dtype=np.float64)
    a = np.asarray(areas_mm2, dtype=np.float64)
    keep = np.isfinite(t) & np.isfinite(a) & (t > 0) & (a > 0)
    t, a = t[keep], a[keep]
    if not len(t):
        raise ValueError("no part with a positive spray time and area")
    x, y = np.log(a / REF_AREA_MM2), np.log(t)
    sxx = float(((x - x.mean()) ** 2).sum())
    if sxx > 1e-12:
        p = float(((x - x.mean()) * (y - y.mean())).sum() / sxx)
        rate = float(np.exp(y.mean() - p * x.mean())) / REF_AREA_MM2
    else:
        p, rate = 1.0, float(t.sum() / a.sum())
    fitted = rate * REF_AREA_MM2 * np.exp(p * x)
    ss_tot = float(((y - y.mean()) ** 2).sum())
    ss_res = float(((y - np.log(fitted)) ** 2).sum())
    ratio = t / fitted
    return SprayRateFit(
        spray_s_per_mm2=rate,
        area_exponent=p,
        parts=len(t),
        r2=1.0 - ss_res / ss_tot if ss_tot > 0 else 1.0,
        ratio_p5=float(np.percentile(ratio, 5)),
        ratio_p50=float(np.median(ratio)),
        ratio_p95=float(np.percentile(ratio, 95)),
    )


RULES = ("part-area", "train-mean", "constant-speed")
"""How a predicted program's time was set: ``part-area`` (``T(area) / n`` per pose),
``train-mean`` (the train split's mean seconds per pose, every part alike), ``constant-speed``
(a run that records neither)."""


@dataclass(frozen=True)
class PartTiming:
    """The :class:`~paintnet.program.Timing` of a predicted program on one part, and its basis.

    ``timing`` is what sidecars store under ``"timing"``; :meth:`to_dict` is stored beside it
    (``"timing_basis"``) so a reader sees which rule set it and from which numbers."""

    timing: Timing
    rule: str
    spray_s_per_mm2: float | None = None
    area_exponent: float | None = None
    part_area_mm2: float | None = None
    intervals: int | None = None
    """Gun-on intervals of the model's output that share the spray time ``T(area)``."""
    fallback: str | None = None
    """Why the part-area rule was not used (None when it was)."""

    @property
    def spray_time_s(self) -> float | None:
        """``T(area)``, the spray time the part-area rule gives the program (else None)."""
        if self.rule != "part-area" or not self.spray_s_per_mm2 or not self.part_area_mm2:
            return None
        return spray_time_for_area(self.spray_s_per_mm2, self.area_exponent, self.part_area_mm2)

    def to_dict(self) -> dict[str, Any]:
        return {
            "rule": self.rule,
            "spray_s_per_mm2": self.spray_s_per_mm2,
            "spray_area_exponent": self.area_exponent,
            "part_area_mm2": self.part_area_mm2,
            "intervals": self.intervals,
            "spray_time_s": self.spray_time_s,
            "fallback": self.fallback,
        }

    def label(self) -> str:
        """One line for tables and logs."""
        if self.rule == "part-area":
            return (
                f"per-pose, part-scaled ({self.timing.seconds_per_pose:.4g} s/pose: "
                f"{self.spray_time_s:.4g} s for {(self.part_area_mm2 or 0) / 1e6:.3g} m² over "
                f"{self.intervals} intervals)"
            )
        return self.timing.label()


def part_timing(
    spray_s_per_mm2: float | None,
    area_exponent: float | None,
    seconds_per_pose: float | None,
    area_mm2: float | None,
    intervals: int,
    gun_speed_mm_s: float,
) -> PartTiming:
    """The per-pose timing of a predicted program on a part of ``area_mm2`` (None: unknown).

    ``T(area) / intervals`` seconds per pose (:func:`spray_time_for_area`) when the run has a
    rate and the area is known;
    else the run's train-split mean ``seconds_per_pose`` (runs trained before the rate existed;
    point-cloud inputs), else constant speed at ``gun_speed_mm_s`` (runs older still). The
    result's ``fallback`` says why the part-area rule was not used; callers log it once."""
    if spray_s_per_mm2 is not None and area_mm2 is not None and area_mm2 > 0 and intervals > 0:
        spp = spray_time_for_area(spray_s_per_mm2, area_exponent, area_mm2) / intervals
        return PartTiming(
            Timing.per_pose(spp),
            "part-area",
            spray_s_per_mm2,
            area_exponent,
            float(area_mm2),
            intervals,
        )
    if spray_s_per_mm2 is None:
        why = "the run stores no spray_s_per_mm2 (trained before runs recorded it)"
    elif area_mm2 is None:
        why = "the part's area is unknown (a point cloud, no mesh)"
    else:
        why = f"no part-scaled time for an area of {area_mm2} mm² and {intervals} intervals"
    area = None if area_mm2 is None else float(area_mm2)
    if seconds_per_pose is not None:
        return PartTiming(
            Timing.per_pose(seconds_per_pose),
            "train-mean",
            spray_s_per_mm2,
            area_exponent,
            area,
            intervals,
            why,
        )
    why = "the run stores no seconds_per_pose (trained before runs recorded it)"
    return PartTiming(
        Timing.constant_speed(gun_speed_mm_s), "constant-speed", None, None, area, None, why
    )


def fallback_message(pt: PartTiming) -> str | None:
    """The one log line for a program not timed by the part-area rule (None when it is)."""
    if pt.rule == "train-mean":
        return (
            f"{pt.fallback}: predicted programs run per-pose at the train split's mean "
            f"{pt.timing.seconds_per_pose:.4g} s/pose, the same spray time on every part"
        )
    if pt.rule == "constant-speed":
        return f"{pt.fallback}: predicted programs run at constant speed {pt.timing.gun_speed_mm_s:.0f} mm/s"
    return None


__all__ = [
    "RULES",
    "REF_AREA_MM2",
    "PartTiming",
    "SprayRateFit",
    "expert_spray_time_s",
    "fallback_message",
    "fit_spray_rate",
    "item_spray_time_s",
    "part_area_mm2",
    "part_timing",
    "spray_time_for_area",
]
