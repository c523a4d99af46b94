"""How long a predicted program sprays: the expert's spray seconds per mm² of part surface.

A predicted program has no time of its own; under per-pose timing each pose stands for a fixed
share of the spraying. Giving every pose the train split's *mean* seconds per pose makes every
predicted program spray the same time whatever the part's size, while the experts spray longer
on larger parts — the big parts' film starves. On the generated data the expert's spray time is
close to proportional to the part's surface area (docs/TRAINING.md, "Timing of predicted
programs"), so a run learns one rate, ``Σ T / Σ A`` over its train split (the total spray seconds
over the total area), and a predicted pose on a part of area ``A`` gets ``rate · A / n`` seconds,
``n`` being the gun-on intervals of the model's output: the program then sprays ``rate · A``.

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
    """The rate ``Σ T / Σ A`` and how well ``T = rate · A`` describes the parts it came from."""

    spray_s_per_mm2: float
    parts: int
    r2: float
    """Coefficient of determination of ``T = rate · A`` (through the origin) over the parts."""
    ratio_p5: float
    """5th percentile of the parts' ``T / (rate · A)`` (1: the rate is exact for the part)."""
    ratio_p50: float
    ratio_p95: float

    def describe(self) -> str:
        """One line for logs."""
        return (
            f"{self.spray_s_per_mm2 * 1e6:.3g} s of spraying per m² of part surface over "
            f"{self.parts} train parts (R² {self.r2:.3f} of spray time ∝ area; a part's spray "
            f"time / rate·area: median {self.ratio_p50:.2f}, 5–95 % {self.ratio_p5:.2f}–"
            f"{self.ratio_p95:.2f})"
        )


def fit_spray_rate(spray_times_s: Sequence[float], areas_mm2: Sequence[float]) -> SprayRateFit:
    """The spray seconds per mm² of ``Σ T / Σ A`` over parts with a positive time and area.

    The ratio of sums weights each part by its area, so the rate is the one that gives the
    whole split its total spray time; ``ValueError`` when no part has both."""
    t = np.asarray(spray_times_s, dtype=np.float64)
    a = np.asarray(areas_mm2, dtype=np.float64)
    keep = np.isfinite(t) & np.isfinite(a) & (t > 0) & (a > 0)
    t, a = t[keep], a[keep]
    if not len(t):
        raise ValueError("no part with a positive spray time and area")
    rate = float(t.sum() / a.sum())
    ss_tot = float(((t - t.mean()) ** 2).sum())
    ss_res = float(((t - rate * a) ** 2).sum())
    ratio = t / (rate * a)
    return SprayRateFit(
        spray_s_per_mm2=rate,
        parts=len(t),
        r2=1.0 - ss_res / ss_tot if ss_tot > 0 else 1.0,
        ratio_p5=float(np.percentile(ratio, 5)),
        ratio_p50=float(np.median(ratio)),
        ratio_p95=float(np.percentile(ratio, 95)),
    )


RULES = ("part-area", "train-mean", "constant-speed")
"""How a predicted program's time was set: ``part-area`` (``rate · area / n`` per pose),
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
    part_area_mm2: float | None = None
    intervals: int | None = None
    """Gun-on intervals of the model's output that share the spray time ``rate · area``."""
    fallback: str | None = None
    """Why the part-area rule was not used (None when it was)."""

    def to_dict(self) -> dict[str, Any]:
        return {
            "rule": self.rule,
            "spray_s_per_mm2": self.spray_s_per_mm2,
            "part_area_mm2": self.part_area_mm2,
            "intervals": self.intervals,
            "spray_time_s": (
                self.spray_s_per_mm2 * self.part_area_mm2
                if self.rule == "part-area" and self.spray_s_per_mm2 and self.part_area_mm2
                else None
            ),
            "fallback": self.fallback,
        }

    def label(self) -> str:
        """One line for tables and logs."""
        if self.rule == "part-area":
            return (
                f"per-pose, part-scaled ({self.timing.seconds_per_pose:.4g} s/pose = "
                f"{(self.spray_s_per_mm2 or 0) * 1e6:.3g} s/m² × {(self.part_area_mm2 or 0) / 1e6:.3g} m²"
                f" / {self.intervals})"
            )
        return self.timing.label()


def part_timing(
    spray_s_per_mm2: float | None,
    seconds_per_pose: float | None,
    area_mm2: float | None,
    intervals: int,
    gun_speed_mm_s: float,
) -> PartTiming:
    """The per-pose timing of a predicted program on a part of ``area_mm2`` (None: unknown).

    ``rate · area / intervals`` seconds per pose when the run has a rate and the area is known;
    else the run's train-split mean ``seconds_per_pose`` (runs trained before the rate existed;
    point-cloud inputs), else constant speed at ``gun_speed_mm_s`` (runs older still). The
    result's ``fallback`` says why the part-area rule was not used; callers log it once."""
    if spray_s_per_mm2 is not None and area_mm2 is not None and area_mm2 > 0 and intervals > 0:
        spp = spray_s_per_mm2 * area_mm2 / intervals
        return PartTiming(
            Timing.per_pose(spp), "part-area", spray_s_per_mm2, float(area_mm2), intervals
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
            Timing.per_pose(seconds_per_pose), "train-mean", spray_s_per_mm2, area, intervals, why
        )
    why = "the run stores no seconds_per_pose (trained before runs recorded it)"
    return PartTiming(
        Timing.constant_speed(gun_speed_mm_s), "constant-speed", None, area, None, why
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
    "PartTiming",
    "SprayRateFit",
    "expert_spray_time_s",
    "fallback_message",
    "fit_spray_rate",
    "item_spray_time_s",
    "part_area_mm2",
    "part_timing",
]
