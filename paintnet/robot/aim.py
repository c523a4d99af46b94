"""Aiming into cells and bins: the least tilt that gets the gun out through the opening.

A painter sprays the inside of a shelf cell or a deep bin from outside: the deposit point is on
the inner face, and the gun leans towards the opening until it and the arm's last link clear the
walls around (:mod:`paintnet.robot.tool`). :func:`clear_tilts` finds, per deposit point,
the least such tilt of the spray direction from ``into`` (the direction into the face) towards
``toward`` (the side away from the opening), on a grid from ``tilt_min`` up to the largest
incidence angle a painter would use (:data:`MAX_INCIDENCE_RAD`, 70° from the normal). The
tilts are then made to change by at most :data:`TILT_SLOPE_RAD_PER_MM` along the stroke (the
smallest such envelope over the needed tilts), so the gun turns smoothly where the need jumps
(at corners), and are checked again. Points no tilt up to the maximum clears get NaN: those are
regions this gun cannot spray at a sensible angle; callers leave them out.
"""

from __future__ import annotations

import numpy as np

from paintnet.geometry.poses import unit_rows
from paintnet.robot.tool import ToolClearance

MAX_INCIDENCE_RAD = float(np.deg2rad(70.0))
TILT_STEP_RAD = float(np.deg2rad(2.5))
TILT_SLOPE_RAD_PER_MM = float(np.deg2rad(0.5))
CLEAR_MARGIN_MM = 1.0
"""Chosen tilts clear the part by this much plus the fast test's own slack (up to
``SUBDIVIDE_MM / √3``, :meth:`ToolClearance.hits`): the executed poses between two waypoints
(their directions interpolated) stay clear."""
DENSE_MM = 25.0
DENSE_RAD = float(np.deg2rad(5.0))


def densify(
    points: np.ndarray, dirs: np.ndarray, step_mm: float = DENSE_MM, step_rad: float = DENSE_RAD
) -> tuple[np.ndarray, np.ndarray]:
    """Waypoints at most ``step_mm`` apart and ``step_rad`` of direction apart, on the same
    polyline with the directions interpolated as :func:`paintnet.synth.paths.execute` does, so
    a tilt chosen per dense waypoint holds along the executed stroke."""
    p, d = np.asarray(points, float), unit_rows(dirs)
    if len(p) < 2:
        return p, d
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    ang = np.arccos(np.clip(np.sum(d[1:] * d[:-1], axis=1), -1.0, 1.0))
    n = np.maximum(np.ceil(seg / step_mm), np.ceil(ang / step_rad)).astype(int)
    n = np.maximum(n, 1)
    out_p, out_d = [p[:1]], [d[:1]]
    for k in range(len(seg)):
        t = (np.arange(1, n[k] + 1) / n[k])[:, None]
        out_p.append((1 - t) * p[k] + t * p[k + 1])
        out_d.append(unit_rows((1 - t) * d[k] + t * d[k + 1]))
    return np.concatenate(out_p), np.concatenate(out_d)


def envelope(need: np.ndarray, arc_mm: np.ndarray, slope: float) -> np.ndarray:
    """The smallest values ``>= need`` (NaN: no need) changing by at most ``slope`` per mm of
    ``arc_mm`` (non-decreasing): a forward and a backward pass."""
    out = np.where(np.isnan(need), -np.inf, need)
    for i in range(1, len(out)):
        out[i] = max(out[i], out[i - 1] - slope * (arc_mm[i] - arc_mm[i - 1]))
    for i in range(len(out) - 2, -1, -1):
        out[i] = max(out[i], out[i + 1] - slope * (arc_mm[i + 1] - arc_mm[i]))
    return out


def tilted_dirs(into: np.ndarray, toward: np.ndarray, tilt: np.ndarray) -> np.ndarray:
    """``cos(t)·into + sin(t)·toward`` per row (``tilt`` broadcast against the rows)."""
    t = np.asarray(tilt, float)[..., None]
    return unit_rows(np.cos(t) * into + np.sin(t) * toward)


def clear_tilts(
    clearance: ToolClearance,
    points: np.ndarray,
    into: np.ndarray,
    toward: np.ndarray,
    tilt_min: float,
    tilt_max: float = MAX_INCIDENCE_RAD,
) -> np.ndarray:
    """``(N,)`` tilts (rad) of the spray direction from ``into`` towards ``toward`` (both
    ``(N, 3)``, unit, ⟂) at which the straight gun at each deposit point ``(N, 3)`` clears the
    part, at least ``tilt_min``, smooth along the points' order; NaN where none up to
    ``tilt_max`` does."""
    p = np.asarray(points, float)
    into = unit_rows(np.broadcast_to(into, p.shape))
    toward = unit_rows(np.broadcast_to(toward, p.shape))
    n = len(p)
    if n == 0:
        return np.zeros(0)
    grid = np.arange(tilt_min, tilt_max + 1e-9, TILT_STEP_RAD)

    def first_clear(rows: np.ndarray, start: np.ndarray) -> np.ndarray:
        """The least grid tilt from index ``start`` up that clears each row (NaN: none);
        the grid is walked upwards and each row leaves it once clear (most clear at once)."""
        out = np.full(len(rows), np.nan)
        pending = np.arange(len(rows))
        for k in range(len(grid)):
            if not len(pending):
                break
            act = pending[start[pending] <= k]
            if not len(act):
                continue
            i = rows[act]
            d = tilted_dirs(into[i], toward[i], np.full(len(i), grid[k]))
            clear = ~clearance.hits(np.concatenate([p[i], d], axis=1), CLEAR_MARGIN_MM, exact=False)
            out[act[clear]] = grid[k]
            pending = np.setdiff1d(pending, act[clear])
        return out

    need = first_clear(np.arange(n), np.zeros(n, dtype=np.int64))
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    for _ in range(4):
        tilt = envelope(need, arc, TILT_SLOPE_RAD_PER_MM)
        test = np.flatnonzero(np.isfinite(tilt) & np.isfinite(need))
        d = tilted_dirs(into[test], toward[test], tilt[test])
        bad = test[
            clearance.hits(np.concatenate([p[test], d], axis=1), CLEAR_MARGIN_MM, exact=False)
        ]
        if not len(bad):
            break
        # The envelope landed on a tilt that hits (clearance is not monotone in the tilt):
        # the next clear grid tilt above it becomes the need there.
        start = np.searchsorted(grid, tilt[bad] - 1e-9)
        need[bad] = first_clear(bad, start)
    else:
        need[bad] = np.nan
        tilt = envelope(need, arc, TILT_SLOPE_RAD_PER_MM)
    return np.where(np.isnan(need) | ~np.isfinite(tilt), np.nan, tilt)
