"""Cuboids: boxes of varying width, depth and height, painted with one raster per face.

The paper's cuboids carry "six simple raster-like paths": the expert rasters each of the six
exterior faces in one boustrophedon stroke with the gun along the face's inward normal, passes
``PASS_SPACING_MM`` apart (a little jitter), along the face's longer side most of the time.
"""

from __future__ import annotations

import numpy as np

from paintnet.conventions import PASS_SPACING_MM
from paintnet.synth.meshes import grid_solid
from paintnet.synth.part import SynthPart, spacing, uniform
from paintnet.synth.paths import Waypoints, raster_rect

SIZE_RANGES_MM = {"width": (400.0, 1750.0), "depth": (300.0, 1400.0), "height": (400.0, 1750.0)}
MAX_CELL_MM = 150.0


def box_faces(
    w: float, d: float, h: float
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, float, float, np.ndarray]]:
    """The six faces of ``[0,w]x[0,d]x[0,h]`` as (origin, u, v, Lu, Lv, outward normal)."""
    ex, ey, ez = np.eye(3)
    o = np.zeros(3)
    return [
        (o + h * ez, ex, ey, w, d, ez),  # top
        (o, ex, ez, w, h, -ey),  # front
        (o + w * ex, ey, ez, d, h, ex),  # right
        (o + d * ey, ex, ez, w, h, ey),  # back
        (o, ey, ez, d, h, -ex),  # left
        (o, ex, ey, w, d, -ez),  # bottom
    ]


def face_raster(
    rng: np.random.Generator,
    origin: np.ndarray,
    u: np.ndarray,
    v: np.ndarray,
    lu: float,
    lv: float,
    normal: np.ndarray,
    spacing_mm: float,
) -> Waypoints:
    """One face's raster; passes along the longer side with probability 0.8."""
    if (lu < lv) == (rng.random() < 0.8):
        origin, u, v, lu, lv = origin, v, u, lv, lu
    pts = raster_rect(origin, u, v, lu, lv, spacing_mm, margin_u_mm=uniform(rng, 0.0, 15.0))
    return Waypoints.new().add(pts, -normal)


def build(rng: np.random.Generator) -> SynthPart:
    w, d, h = (round(uniform(rng, *SIZE_RANGES_MM[k])) for k in ("width", "depth", "height"))
    mesh = grid_solid(
        np.array([0.0, w]),
        np.array([0.0, d]),
        np.array([0.0, h]),
        np.ones((1, 1, 1), bool),
        MAX_CELL_MM,
    )
    s = spacing(rng, PASS_SPACING_MM)
    faces = box_faces(w, d, h)
    first_side = int(rng.integers(4))  # which side face the programmer starts the sides with
    order = [0, *[1 + (first_side + k) % 4 for k in range(4)], 5]
    strokes = [face_raster(rng, *faces[i], s) for i in order]
    return SynthPart(
        mesh, strokes, f"box_h{h}_w{w}_d{d}", {"w": w, "d": d, "h": h, "spacing_mm": s}
    )
