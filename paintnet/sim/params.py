"""Spray gun and evaluation parameters of the open paint simulator, as one frozen dataclass.

Defaults describe an HVLP-like conic gun ([spray practice] in docs/REFERENCES.md): nozzle
``standoff_mm`` = 120 mm behind the deposit point, a 100 mm footprint radius on the plane at
standoff (half-angle ≈ 39.8°), a beta profile with β = 2 (parabolic) and a gun speed of 400 mm/s,
all taken from :mod:`paintnet.conventions` so that the synthetic expert, the raster planner and the
simulator agree.

Flux scale. ``peak_rate_um_s`` is the film growth rate at the footprint centre on a plate held
perpendicular at standoff. For the beta profile one straight pass at speed ``v`` leaves a peak
film of ``peak_rate_um_s * ∫(1 - x²/R²)^(β-1) dx / v``; with the defaults (β = 2, R = 100 mm,
v = 400 mm/s) that is ``60 * (4R/3) / 400 = 20 µm`` — a realistic single coat (10–30 µm). Passes
100 mm apart (50 % overlap) then give 20–26 µm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from paintnet.config_keys import JsonConfig, setting
from paintnet.conventions import FOOTPRINT_RADIUS_MM, GUN_SPEED_MM_S, STANDOFF_MM
from paintnet.errors import InputError

PROFILES = ("beta", "gaussian")


@dataclass(frozen=True)
class SprayParams(JsonConfig):
    """Everything that determines a simulated film (saved with every report).

    Attributes:
        standoff_mm: nozzle-to-deposit-point distance along the spray direction.
        footprint_radius_mm: radius of the flux footprint on the plane at standoff; nothing is
            deposited outside the cone it spans (for both profiles).
        profile: ``"beta"`` (``(1 - r²/R²)^(β-1)``, Balkan & Arikan) or ``"gaussian"``
            (``exp(-r²/2σ²)`` truncated at the footprint radius).
        beta: exponent β of the beta profile (β = 2: parabolic; larger: more peaked).
        gaussian_sigma_mm: σ of the Gaussian profile.
        peak_rate_um_s: film growth rate (µm/s) at the footprint centre, on the standoff plane.
        gun_speed_mm_s: constant travel speed of the deposit point along a stroke.
        dwell_s: how long a single-pose (or zero-length) stroke is held.
        step_mm: arc-length step at which strokes are re-sampled for time integration, whatever
            their input sampling (a tenth of the footprint radius by default).
        reach_mm: how far beyond the standoff plane (along the spray axis) paint still lands;
            deeper points get nothing. Bounds the work per gun position.
        max_edge_mm: the part is subdivided until no edge is longer than this before the film is
            evaluated (original vertices keep their indices).
        eval_cell_mm: a mesh with more than 4 vertices per ``eval_cell_mm²`` (a scan, fine CAD)
            is evaluated on one vertex per cubic cell of this size and facing instead
            (:mod:`paintnet.sim.surface`), so cost follows the part's area (0: never).
        ray_eps_mm: occlusion segments stop this short of the surface point, so a point's own
            triangles never shadow it.
        occlusion: ray-cast visibility from the nozzle (turn off only for experiments).
        two_sided: use ``|cos γ|``, i.e. ignore which way vertex normals point — for meshes with
            inconsistent winding or single-sheet parts; with occlusion on, the hidden side of a
            closed part still gets nothing. Off by default: back faces get nothing.
        target_film_um: film thickness that counts as "painted" in the absolute metrics.
        pc_percentile: the PC threshold percentile of the non-zero reference film (paper: 10).
    """

    CONFIG_NAME = "spray parameter"

    standoff_mm: float = setting(STANDOFF_MM, low=0, low_open=True)
    footprint_radius_mm: float = setting(FOOTPRINT_RADIUS_MM, low=0, low_open=True)
    profile: str = setting("beta", choices=PROFILES)
    beta: float = setting(2.0, low=1)
    gaussian_sigma_mm: float = setting(0.5 * FOOTPRINT_RADIUS_MM, low=0, low_open=True)
    peak_rate_um_s: float = setting(60.0, low=0)
    gun_speed_mm_s: float = setting(GUN_SPEED_MM_S, low=0, low_open=True)
    dwell_s: float = setting(0.05, low=0)
    step_mm: float = setting(0.1 * FOOTPRINT_RADIUS_MM, low=0, low_open=True)
    reach_mm: float = setting(100.0, low=0)
    max_edge_mm: float = setting(20.0, low=0, low_open=True)
    eval_cell_mm: float = setting(
        10.0, "evaluate meshes finer than this on one vertex per cell (0: on every vertex)", low=0
    )
    ray_eps_mm: float = setting(1.0, low=0, cli=False)
    occlusion: bool = setting(True, cli=False)
    two_sided: bool = setting(
        False, "paint faces whatever their winding (the default for non-manifold meshes)"
    )
    target_film_um: float = setting(15.0, low=0)
    pc_percentile: float = setting(10.0, low=0, high=100, high_open=True, cli=False)

    def __post_init__(self) -> None:
        if self.profile not in PROFILES:
            raise InputError(f"unknown spray profile {self.profile!r}; use one of {PROFILES}")
        positive = (
            "standoff_mm",
            "footprint_radius_mm",
            "gaussian_sigma_mm",
            "gun_speed_mm_s",
            "step_mm",
            "max_edge_mm",
        )
        for name in positive:
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise InputError(f"spray parameter {name} must be positive and finite, got {v}")
        nonneg = ("peak_rate_um_s", "dwell_s", "reach_mm", "ray_eps_mm", "target_film_um",
                  "eval_cell_mm")  # fmt: skip
        for name in nonneg:
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise InputError(f"spray parameter {name} must be >= 0 and finite, got {v}")
        if not self.beta >= 1:
            raise InputError(f"beta exponent must be >= 1, got {self.beta}")
        if not 0 <= self.pc_percentile < 100:
            raise InputError(f"pc_percentile must be in [0, 100), got {self.pc_percentile}")

    @property
    def half_angle_rad(self) -> float:
        """Half-angle of the spray cone spanned by the footprint at standoff."""
        return math.atan2(self.footprint_radius_mm, self.standoff_mm)
