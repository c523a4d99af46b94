"""Windows: rectangular frames with mullions and transoms, open through-holes, optional rebate.

Frame in the part's frame: width along x, depth along y (front face at y=0, back at y=D), height
along z. Profiles vary by member widths (a deeper sill at the bottom), depth, and a rebate: a step
that widens the openings over the front or the back part of the depth.

Expert strokes follow the members, the way a programmer teaches a frame:

* one loop around the outer sides (gun normal, swinging around the corners);
* one loop along the outer frame's front face and one along its back face;
* one front and one back stroke per mullion and per transom;
* two loops around each opening's reveal (the inner edges), the gun tilted 25–40° in from the
  front and from the back (with a rebate, one per part of the stepped reveal, at 15°, and a
  third one on the step).

Members and sides wider than a single pass paints get two or more passes in the same stroke.

The configurations (mullions, transoms, rebate) are drawn among those that give 5–15 strokes,
the paper's 10 ± 5.
"""

from __future__ import annotations

from itertools import product

import numpy as np

from paintnet.conventions import PASS_SPACING_MM
from paintnet.geometry.poses import unit_rows
from paintnet.synth.meshes import grid_solid
from paintnet.synth.part import SynthPart, spacing, uniform
from paintnet.synth.paths import Waypoints, corner_loop, pass_offsets, tilted

STROKE_RANGE = (5, 15)
MIN_OPENING_MM = 260.0
MAX_CELL_MM = 160.0
BLEND_MM = 80.0
REBATE_TILT = np.deg2rad(15.0)
EX, EY, EZ = np.eye(3)


def stroke_count(mullions: int, transoms: int, rebate: bool) -> int:
    openings = (mullions + 1) * (transoms + 1)
    return 1 + 2 * (1 + mullions + transoms) + (3 if rebate else 2) * openings


CONFIGS = [
    (m, t, r)
    for m, t, r in product(range(4), range(3), (False, True))
    if STROKE_RANGE[0] <= stroke_count(m, t, r) <= STROKE_RANGE[1]
]
"""(mullions, transoms, rebate) combinations whose expert program has 5–15 strokes."""


def split_span(rng: np.random.Generator, lo: float, hi: float, n: int, bar: float) -> list[float]:
    """Positions of ``n`` bars of width ``bar`` splitting ``[lo, hi]`` into ``n+1`` openings of
    similar size; returns the bars' lower edges."""
    free = hi - lo - n * bar
    share = rng.uniform(0.8, 1.2, n + 1)
    widths = free * share / share.sum()
    edges, x = [], lo
    for k in range(n):
        x += widths[k]
        edges.append(x)
        x += bar
    return edges


def reveal_loop(
    box: tuple[float, float, float, float], y_mm: float, side: float, tilt: float
) -> Waypoints:
    """Loop around an opening ``(x0, x1, z0, z1)`` on its reveal at depth ``y_mm``; the gun leans
    in from the front (``side=+1``, spraying towards +y) or the back (``side=-1``)."""
    x0, x1, z0, z1 = box
    corners = [
        np.array([x0, y_mm, z0]),
        np.array([x1, y_mm, z0]),
        np.array([x1, y_mm, z1]),
        np.array([x0, y_mm, z1]),
    ]
    normals = [EZ, -EX, -EZ, EX]  # outward normals of the reveal faces: bottom, right, top, left
    into = side * EY
    face_dirs = [tilted(-n, into, tilt) for n in normals]
    corner_dirs = [tilted(unit_rows(-(normals[k - 1] + normals[k])), into, tilt) for k in range(4)]
    return corner_loop(corners, face_dirs, corner_dirs, overlap_mm=100.0, blend_mm=BLEND_MM)


def joined(loops: list[Waypoints]) -> Waypoints:
    """Several passes as one stroke (the gun stays on while it moves to the next one)."""
    wp = Waypoints.new()
    for lp in loops:
        wp.points += lp.points
        wp.dirs += lp.dirs
    return wp


def side_loops(width: float, height: float, depth: float, s: float) -> Waypoints:
    """Loops around the outer sides (bottom, right, top, left), as many as the depth needs."""
    side_n = [-EZ, EX, EZ, -EX]
    face_dirs = [-n for n in side_n]
    corner_dirs = [unit_rows(-(side_n[k - 1] + side_n[k])) for k in range(4)]
    loops = []
    for y in pass_offsets(depth, s):
        c = [
            np.array([0, y, 0]),
            np.array([width, y, 0]),
            np.array([width, y, height]),
            np.array([0, y, height]),
        ]
        loops.append(corner_loop(c, face_dirs, corner_dirs, 100.0))
    return joined(loops)


def frame_loops(
    frame: dict[str, float],
    narrow: float,
    width: float,
    height: float,
    y: float,
    d: np.ndarray,
    s: float,
) -> Waypoints:
    """Loops along the outer frame's front (or back) face, one per pass across the members;
    ``narrow``: how much a rebate takes off the members' inner side on this face."""
    widths = {k: v - narrow for k, v in frame.items()}
    n = max(len(pass_offsets(w, s)) for w in widths.values())
    inset = {
        k: (np.array([w / 2]) if n == 1 else np.linspace(min(30.0, w / 2), w - min(30.0, w / 2), n))
        for k, w in widths.items()
    }
    loops = []
    for j in range(n):
        hl, hr, hb, ht = (inset[k][j] for k in ("left", "right", "bottom", "top"))
        c = [
            np.array([hl, y, hb]),
            np.array([width - hr, y, hb]),
            np.array([width - hr, y, height - ht]),
            np.array([hl, y, height - ht]),
        ]
        loops.append(corner_loop(c, [d] * 4, [d] * 4, 100.0))
    return joined(loops)


def bar_passes(
    lo: np.ndarray,
    hi: np.ndarray,
    across: np.ndarray,
    bar: float,
    narrow: float,
    d: np.ndarray,
    s: float,
) -> Waypoints:
    """Passes along a mullion or transom face from ``lo`` to ``hi`` (its centreline, running into
    the frame), spread across its width ``bar - 2*narrow``; up and down in one stroke."""
    w = bar - 2 * narrow
    pts = []
    for k, off in enumerate(pass_offsets(w, s) - w / 2):
        a, b = (lo, hi) if k % 2 == 0 else (hi, lo)
        pts += [a + off * across, b + off * across]
    return Waypoints.new().add(np.array(pts), d)


def build(rng: np.random.Generator) -> SynthPart:
    mullions, transoms, rebate = CONFIGS[int(rng.integers(len(CONFIGS)))]
    f = uniform(rng, 55.0, 110.0)  # frame member width
    frame = {"left": f, "right": f, "top": f, "bottom": f * uniform(rng, 1.0, 1.6)}
    bar = uniform(rng, 50.0, min(f + 10.0, 95.0))  # mullion / transom width
    depth = uniform(rng, 60.0, 140.0)
    w_min = frame["left"] + frame["right"] + mullions * bar + (mullions + 1) * MIN_OPENING_MM
    h_min = frame["top"] + frame["bottom"] + transoms * bar + (transoms + 1) * MIN_OPENING_MM
    width = uniform(rng, max(1000.0, w_min), max(2200.0, w_min + 200.0))
    height = uniform(rng, max(1000.0, h_min), max(2300.0, h_min + 200.0))
    mx = split_span(rng, frame["left"], width - frame["right"], mullions, bar)
    tz = split_span(rng, frame["bottom"], height - frame["top"], transoms, bar)
    xb = [frame["left"], *[v for x in mx for v in (x, x + bar)], width - frame["right"]]
    zb = [frame["bottom"], *[v for z in tz for v in (z, z + bar)], height - frame["top"]]
    openings = [
        (xb[2 * i], xb[2 * i + 1], zb[2 * j], zb[2 * j + 1])
        for j in range(transoms + 1)
        for i in range(mullions + 1)
    ]
    r = uniform(rng, 10.0, min(25.0, (bar - 20.0) / 2)) if rebate else 0.0
    rebate_front = bool(rng.random() < 0.5)
    y_step = depth * uniform(rng, 0.35, 0.6)
    wide = [(x0 - r, x1 + r, z0 - r, z1 + r) for x0, x1, z0, z1 in openings]
    # Grid cells: a cell is solid unless its centre lies in an opening of its depth layer.
    xs = np.unique([0.0, width, *[o[k] for o in openings + wide for k in (0, 1)]])
    zs = np.unique([0.0, height, *[o[k] for o in openings + wide for k in (2, 3)]])
    ys = np.array([0.0, y_step, depth]) if rebate else np.array([0.0, depth])
    xc, yc, zc = (0.5 * (a[1:] + a[:-1]) for a in (xs, ys, zs))
    occ = np.ones((len(xc), len(yc), len(zc)), bool)
    for iy, y in enumerate(yc):
        front_layer = y < y_step
        holes = wide if rebate and front_layer == rebate_front else openings
        for x0, x1, z0, z1 in holes:
            inside = ((xc > x0) & (xc < x1))[:, None] & ((zc > z0) & (zc < z1))[None, :]
            occ[:, iy, :] &= ~inside
    mesh = grid_solid(xs, ys, zs, occ, MAX_CELL_MM)

    s = spacing(rng, PASS_SPACING_MM)
    strokes = [side_loops(width, height, depth, s)]
    for y, d in ((0.0, EY), (depth, -EY)):
        narrow = r if rebate and (y == 0.0) == rebate_front else 0.0
        strokes.append(frame_loops(frame, narrow, width, height, y, d, s))
    for y, d in ((0.0, EY), (depth, -EY)):
        narrow = r if rebate and (y == 0.0) == rebate_front else 0.0
        for x in (v + bar / 2 for v in mx):
            lo, hi = (
                np.array([x, y, frame["bottom"] / 2]),
                np.array([x, y, height - frame["top"] / 2]),
            )
            strokes.append(bar_passes(lo, hi, EX, bar, narrow, d, s))
        for z in (v + bar / 2 for v in tz):
            lo, hi = (
                np.array([frame["left"] / 2, y, z]),
                np.array([width - frame["right"] / 2, y, z]),
            )
            strokes.append(bar_passes(lo, hi, EZ, bar, narrow, d, s))
    tilt = np.deg2rad(uniform(rng, 25.0, 40.0))
    for o, ow in zip(openings, wide, strict=True):
        if not rebate:
            strokes.append(reveal_loop(o, 0.4 * depth, +1.0, tilt))
            strokes.append(reveal_loop(o, 0.6 * depth, -1.0, tilt))
            continue
        front_box, back_box = (ow, o) if rebate_front else (o, ow)
        # One loop per part of the stepped reveal, nearly square to it (each part gets only one).
        strokes.append(reveal_loop(front_box, y_step / 2, +1.0, REBATE_TILT))
        strokes.append(reveal_loop(back_box, (y_step + depth) / 2, -1.0, REBATE_TILT))
        # The step itself, square on from the open (wide) side.
        x0, x1, z0, z1 = o
        h = r / 2
        c = [
            np.array([x0 - h, y_step, z0 - h]),
            np.array([x1 + h, y_step, z0 - h]),
            np.array([x1 + h, y_step, z1 + h]),
            np.array([x0 - h, y_step, z1 + h]),
        ]
        d_step = EY if rebate_front else -EY
        strokes.append(corner_loop(c, [d_step] * 4, [d_step] * 4, 100.0))
    name = f"window_{mullions}m{transoms}t{'r' if rebate else ''}_w{round(width)}_h{round(height)}"
    params = {
        "mullions": mullions,
        "transoms": transoms,
        "rebate_mm": r,
        "depth_mm": depth,
        "width_mm": width,
        "height_mm": height,
    }
    return SynthPart(mesh, strokes, name, params)
