"""Shelves: open-front shelf units with a varying number of shelves and of dividers per row.

Frame: width along x, depth along y (open front at y=0, closed back panel at y=D), height along
z. Panels (sides, top, bottom, shelves, dividers, back) have their own thicknesses; each row of
cells has its own number of dividers, so the units are highly concave and diverse.

Expert strokes:

* one raster per exterior face: top, bottom, left, right, back;
* the front edges of the horizontal panels as one boustrophedon (joined along the side
  panels' front edges), and per row with dividers one stroke snaking over the dividers' front
  edges;
* one stroke per cell, reached through the open front: loops around the cell (floor, side
  wall, ceiling, side wall) at depth stations from the front to the back, the gun tilted at
  least 20–35° (drawn per part) towards the back and swung into the inner edges, then a raster
  of the cell's back panel (a stroke of its own in cells larger than 0.12 m²).

Every pose is one a real gun can be at (:mod:`paintnet.robot.tool`: the straight 300 mm
gun, the arm's last link and its forearm in line, behind the nozzle at the 120 mm standoff,
clear of the part): a loop pose leans further towards the back, by the least angle that gets
the arm out through the open front (:mod:`paintnet.robot.aim`; deep in a low cell up to 70°
from the normal), and the back raster's border passes lean in from the walls. Where a loop
would need more than 70° (the deepest stations of deep, low or narrow cells, at the corners
first) the stations are spread up to the deepest depth at which a whole loop fits, so the
back of such a cell's walls is painted only by the spray of the last loop and the back raster.

Rows and dividers are drawn so that the program has 6–34 strokes (the paper's 20 ± 14).
"""

from __future__ import annotations

import numpy as np

from paintnet.conventions import PASS_SPACING_MM
from paintnet.geometry.poses import unit_rows
from paintnet.robot.aim import clear_tilts, densify, tilted_dirs
from paintnet.robot.tool import ToolClearance
from paintnet.synth.cuboids import box_faces, face_raster
from paintnet.synth.meshes import grid_solid
from paintnet.synth.part import SynthPart, spacing, uniform
from paintnet.synth.paths import Waypoints, corner_loop, pass_offsets, raster_rect

STROKE_RANGE = (6, 34)
EXTERIOR_STROKES = 6
MIN_CELL_W_MM = 230.0
MIN_CELL_H_MM = 210.0
MAX_CELL_MM = 200.0
BACK_MARGIN_MM = 30.0
BLEND_MM = 80.0
BIG_CELL_MM2 = 0.12e6
EX, EY, EZ = np.eye(3)


def draw_layout(rng: np.random.Generator, width: float, height: float, t: float) -> list[int]:
    """Cells per row (bottom to top) such that the stroke count stays in range."""
    max_rows = max(1, int((height - t) // (MIN_CELL_H_MM + t)))
    max_cols = max(1, int((width - t) // (MIN_CELL_W_MM + t)))
    while True:
        rows = int(rng.integers(1, min(max_rows, 7) + 1))
        cells = [int(rng.integers(1, min(max_cols, 6) + 1)) for _ in range(rows)]
        h_cell = (height - (rows + 1) * t) / rows
        n = EXTERIOR_STROKES + sum(c > 1 for c in cells)
        n += sum(c * strokes_per_cell((width - (c + 1) * t) / c, h_cell) for c in cells)
        if STROKE_RANGE[0] <= n <= STROKE_RANGE[1]:
            return cells


def strokes_per_cell(w_cell: float, h_cell: float) -> int:
    """A large cell's back panel is rastered as a stroke of its own."""
    return 2 if w_cell * h_cell > BIG_CELL_MM2 else 1


FACE_INTO = [-EZ, EX, EZ, -EX]  # into the floor, right wall, ceiling, left wall
CORNER_INTO = [unit_rows(FACE_INTO[k - 1] + FACE_INTO[k]) for k in range(4)]
STATION_STEP_MM = 15.0
BACK_INSET_MM = 100.0


def station_loop(
    box: tuple[float, float, float, float], y: float, tilt: float, clearance: ToolClearance
) -> Waypoints | None:
    """The loop round a cell at depth ``y``, each pose tilted towards the back by the least
    angle >= ``tilt`` that gets the gun out through the open front; None if some pose needs
    more than :data:`paintnet.robot.aim.MAX_INCIDENCE_RAD`."""
    x0, x1, z0, z1 = box
    c = [np.array(v, float) for v in ([x0, y, z0], [x1, y, z0], [x1, y, z1], [x0, y, z1])]
    p, into = densify(*corner_loop(c, FACE_INTO, CORNER_INTO, blend_mm=BLEND_MM).arrays())
    t = clear_tilts(clearance, p, into, EY, tilt)
    if np.isnan(t).any():
        return None
    return Waypoints.new().add(p, tilted_dirs(into, EY, t))


def cell_loops(
    box: tuple[float, float, float, float], depth_in: float, s: float, tilt: float,
    clearance: ToolClearance,
) -> list[Waypoints]:  # fmt: skip
    """Loops at depth stations from the front to the back. Deep in a low or narrow cell no
    tilt up to the largest incidence clears the gun: then the stations are spread evenly up
    to the deepest depth where a whole loop fits (the back corners get the back raster's and
    the last loop's film only)."""
    ys = pass_offsets(depth_in, s)
    last = station_loop(box, float(ys[-1]), tilt, clearance)
    if last is not None:
        loops = [station_loop(box, float(y), tilt, clearance) for y in ys[:-1]]
        return [lp for lp in [*loops, last] if lp is not None]
    y_max = float(ys[-1]) - STATION_STEP_MM
    while y_max > 0.0 and (last := station_loop(box, y_max, tilt, clearance)) is None:
        y_max -= STATION_STEP_MM
    if last is None:
        return []
    front = ys[ys < y_max]
    stations = np.linspace(front[0], y_max, len(ys))[:-1] if len(front) else []
    loops = [station_loop(box, float(y), tilt, clearance) for y in stations]
    return [lp for lp in [*loops, last] if lp is not None]


def back_raster(
    box: tuple[float, float, float, float], depth_in: float, s: float, clearance: ToolClearance
) -> Waypoints:
    """The cell's back panel: a raster with the gun straight at it, leaning in from the walls
    near its edges by the least angle that keeps the gun and the last link off them (the
    passes stay ``BACK_MARGIN_MM`` from the walls, so the panel's border is painted)."""
    x0, x1, z0, z1 = box
    corner = np.array([x0, depth_in, z0])
    pts = raster_rect(corner, EX, EZ, x1 - x0, z1 - z0, s, margin_u_mm=BACK_MARGIN_MM)
    p, into = densify(pts, np.broadcast_to(EY, pts.shape))
    # Lean towards the nearest walls (the gun away from them): from the panel's middle part.
    inset = np.minimum(BACK_INSET_MM, 0.5 * np.array([x1 - x0, z1 - z0]))
    lo, hi = np.array([x0, z0]) + inset, np.array([x1, z1]) - inset
    out = p[:, [0, 2]] - np.clip(p[:, [0, 2]], lo, hi)
    toward = np.zeros_like(p)
    toward[:, [0, 2]] = out
    toward[np.linalg.norm(out, axis=1) < 1e-9] = EX  # the middle: no lean needed
    t = clear_tilts(clearance, p, into, unit_rows(toward), 0.0)
    keep = np.isfinite(t)
    return Waypoints.new().add(p[keep], tilted_dirs(into[keep], unit_rows(toward[keep]), t[keep]))


def cell_strokes(
    box: tuple[float, float, float, float], depth_in: float, s: float, tilt: float,
    clearance: ToolClearance,
) -> list[Waypoints]:  # fmt: skip
    """Paint one cell ``(x0, x1, z0, z1)`` open at y=0 with its back at ``depth_in``: loops at
    depth stations (:func:`cell_loops`), then the back panel (:func:`back_raster`), a stroke
    of its own in a large cell."""
    wp = Waypoints.new()
    for lp in cell_loops(box, depth_in, s, tilt, clearance):
        wp.points += lp.points
        wp.dirs += lp.dirs
    back = back_raster(box, depth_in, s, clearance)
    if strokes_per_cell(box[1] - box[0], box[3] - box[2]) == 2:
        return [wp, back]
    wp.points += back.points
    wp.dirs += back.dirs
    return [wp]


def translated(strokes: list[Waypoints], offset: np.ndarray) -> list[Waypoints]:
    return [Waypoints([p + offset for p in w.points], list(w.dirs)) for w in strokes]


def build(rng: np.random.Generator) -> SynthPart:
    width = uniform(rng, 600.0, 1800.0)
    height = uniform(rng, 600.0, 1900.0)
    depth = uniform(rng, 300.0, 550.0)
    t = uniform(rng, 18.0, 32.0)  # panel thickness
    tb = uniform(rng, 8.0, t)  # back panel
    cells = draw_layout(rng, width, height, t)
    rows = len(cells)
    h_cell = (height - (rows + 1) * t) / rows
    z_panels = [k * (h_cell + t) for k in range(rows + 1)]  # lower faces of horizontal panels
    x_cuts: set[float] = {0.0, t, width - t, width}
    dividers = []  # per row: lower x of each divider
    for k, c in enumerate(cells):
        w_cell = (width - (c + 1) * t) / c
        dividers.append([t + j * (w_cell + t) + w_cell for j in range(c - 1)])
        x_cuts.update(v for x in dividers[k] for v in (x, x + t))
    z_cuts = {v for z in z_panels for v in (z, z + t)}
    xs, zs = np.array(sorted(x_cuts)), np.array(sorted(z_cuts))
    ys = np.array([0.0, depth - tb, depth])
    xc, zc = 0.5 * (xs[1:] + xs[:-1]), 0.5 * (zs[1:] + zs[:-1])
    occ = np.ones((len(xc), 2, len(zc)), bool)
    boxes = []  # cell interiors (x0, x1, z0, z1)
    for k, c in enumerate(cells):
        z0, z1 = z_panels[k] + t, z_panels[k + 1]
        edges = [t, *[v for x in dividers[k] for v in (x, x + t)], width - t]
        for j in range(c):
            x0, x1 = edges[2 * j], edges[2 * j + 1]
            boxes.append((x0, x1, z0, z1))
            occ[np.ix_((xc > x0) & (xc < x1), [0], (zc > z0) & (zc < z1))] = False
    mesh = grid_solid(xs, ys, zs, occ, MAX_CELL_MM)

    s = spacing(rng, PASS_SPACING_MM)
    faces = box_faces(width, depth, height)  # top, front, right, back, left, bottom
    strokes = [face_raster(rng, *faces[i], s) for i in (0, 2, 3, 4, 5)]
    # Front edges of the horizontal panels, top to bottom, joined along the side panels' edges.
    zc_panels = [z + t / 2 for z in reversed(z_panels)]
    front = Waypoints.new()
    for k, z in enumerate(zc_panels):
        a, b = (t / 2, width - t / 2) if k % 2 == 0 else (width - t / 2, t / 2)
        front.add(np.array([[a, 0.0, z], [b, 0.0, z]]), EY)
    strokes.append(front)
    for k, divs in enumerate(dividers):
        if not divs:
            continue
        lo, hi = z_panels[k] + t / 2, z_panels[k + 1] + t / 2
        wp = Waypoints.new()
        for j, x in enumerate(divs):
            a, b = (hi, lo) if j % 2 == 0 else (lo, hi)
            wp.add(np.array([[x + t / 2, 0.0, a], [x + t / 2, 0.0, b]]), EY)
        strokes.append(wp)
    tilt = np.deg2rad(uniform(rng, 20.0, 35.0))
    # Cells of one size are the same cavity behind the same front (the gun leaves through it):
    # their strokes differ by a translation.
    clearance = ToolClearance(mesh)
    done: dict[tuple[float, float], tuple[np.ndarray, list[Waypoints]]] = {}
    for box in boxes:
        key = (round(box[1] - box[0], 6), round(box[3] - box[2], 6))
        origin = np.array([box[0], 0.0, box[2]])
        if key not in done:
            done[key] = (origin, cell_strokes(box, depth - tb, s, tilt, clearance))
        first, cell = done[key]
        strokes += translated(cell, origin - first)
    name = f"shelf_{rows}r{sum(cells)}c_w{round(width)}_h{round(height)}_d{round(depth)}"
    params = {
        "cells_per_row": cells,
        "width_mm": width,
        "height_mm": height,
        "depth_mm": depth,
        "panel_mm": t,
        "spacing_mm": s,
    }
    return SynthPart(mesh, strokes, name, params)
