"""Building blocks of expert strokes: waypoint polylines, rasters, tilts, constant-speed timing.

An expert stroke is first written as *waypoints* — deposit points on the surface with the spray
direction wanted there, the way a paint programmer teaches a robot — and then executed at a
constant gun speed and sampled every ``dt_s`` like the real PaintNet programs (4 ms, recorded from
the robot's kinematics). Corners are taught as the deposit point pausing on the edge while the
gun swings, so the time between two waypoints is set by whichever moves more: the deposit point
or the nozzle (``standoff_mm`` behind it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from paintnet.conventions import STANDOFF_MM
from paintnet.geometry.poses import unit_rows


@dataclass
class Waypoints:
    """A taught stroke: deposit points ``(k, 3)`` mm and spray directions ``(k, 3)`` (unit)."""

    points: list[np.ndarray]
    dirs: list[np.ndarray]

    @classmethod
    def new(cls) -> Waypoints:
        return cls([], [])

    def add(self, points: np.ndarray, dirs: np.ndarray) -> Waypoints:
        """Append points with one direction each (or one direction for all)."""
        p = np.atleast_2d(np.asarray(points, dtype=np.float64))
        d = np.atleast_2d(np.asarray(dirs, dtype=np.float64))
        d = np.broadcast_to(d, p.shape)
        self.points.append(p)
        self.dirs.append(unit_rows(d))
        return self

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return np.concatenate(self.points), np.concatenate(self.dirs)


def tilted(into: np.ndarray, toward: np.ndarray, tilt_rad: float) -> np.ndarray:
    """A spray direction at ``tilt_rad`` from ``into`` (the direction into the surface, i.e. the
    negated outward normal) leaning towards ``toward`` (both unit, roughly perpendicular)."""
    return unit_rows(np.cos(tilt_rad) * np.asarray(into) + np.sin(tilt_rad) * np.asarray(toward))


def sweep(point: np.ndarray, d_from: np.ndarray, d_to: np.ndarray, steps: int = 4) -> np.ndarray:
    """Directions for swinging the gun about a fixed deposit point (an edge), ``(steps+1, 3)``."""
    t = np.linspace(0.0, 1.0, steps + 1)[:, None]
    return unit_rows((1 - t) * np.asarray(d_from) + t * np.asarray(d_to))


EDGE_PASS_MM = 30.0
"""Outermost passes run this far inside a face's edges: with a 100 mm parabolic footprint a
single pass leaves >= 3/4 of its peak film only within ~40 mm of its line, so an edge band
wider than that would stay thin."""


def pass_offsets(width_mm: float, spacing_mm: float, edge_mm: float = EDGE_PASS_MM) -> np.ndarray:
    """Offsets of parallel passes across a band ``width_mm`` wide: one in the middle of a narrow
    band, else evenly from ``edge_mm`` to ``width - edge_mm`` at most ``spacing_mm`` apart."""
    if width_mm <= 2 * edge_mm + 20.0:
        return np.array([width_mm / 2])
    n = int(np.ceil((width_mm - 2 * edge_mm) / spacing_mm - 1e-9)) + 1
    return np.linspace(edge_mm, width_mm - edge_mm, n)


def raster_rect(
    origin: np.ndarray,
    u_axis: np.ndarray,
    v_axis: np.ndarray,
    length_u_mm: float,
    length_v_mm: float,
    spacing_mm: float,
    margin_u_mm: float = 0.0,
) -> np.ndarray:
    """Boustrophedon waypoints over the rectangle ``origin + [0,Lu]·u + [0,Lv]·v``.

    Passes run along ``u`` at :func:`pass_offsets` across ``v`` (at most ``spacing_mm`` apart,
    the outermost ones ``EDGE_PASS_MM`` inside the edges); consecutive passes are joined along
    the rectangle's ``u`` ends, which lie on the face.
    """
    vs = pass_offsets(length_v_mm, spacing_mm)
    u0, u1 = margin_u_mm, length_u_mm - margin_u_mm
    pts = []
    for k, v in enumerate(vs):
        a, b = (u0, u1) if k % 2 == 0 else (u1, u0)
        pts.append(origin + a * u_axis + v * v_axis)
        pts.append(origin + b * u_axis + v * v_axis)
    return np.array(pts)


def execute(
    points: np.ndarray,
    dirs: np.ndarray,
    speed_mm_s: float,
    dt_s: float,
    standoff_mm: float = STANDOFF_MM,
) -> np.ndarray:
    """Run a taught stroke at constant speed and sample it every ``dt_s``: ``(n, 6)`` poses.

    Between waypoints the deposit point moves linearly and the direction is interpolated
    linearly and renormalised. The progress per segment is ``max(|Δp|, |Δnozzle|)``, so a gun
    swing about an edge takes the time the nozzle needs to travel its arc.
    """
    p = np.asarray(points, dtype=np.float64)
    d = unit_rows(dirs)
    nozzle = p - standoff_mm * d
    seg = np.maximum(
        np.linalg.norm(np.diff(p, axis=0), axis=1), np.linalg.norm(np.diff(nozzle, axis=0), axis=1)
    )
    keep = np.concatenate([[True], seg > 1e-9])
    p, d, seg = p[keep], d[keep], seg[keep[1:]]
    if len(p) == 1:
        return np.concatenate([p, d], axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    step = speed_mm_s * dt_s
    t = np.arange(int(np.floor(s[-1] / step + 1e-9)) + 1) * step
    k = np.clip(np.searchsorted(s, t, side="right") - 1, 0, len(s) - 2)
    w = ((t - s[k]) / (s[k + 1] - s[k]))[:, None]
    pos = (1 - w) * p[k] + w * p[k + 1]
    di = unit_rows((1 - w) * d[k] + w * d[k + 1])
    return np.concatenate([pos, di], axis=1)


def corner_loop(
    corners: list[np.ndarray],
    face_dirs: list[np.ndarray],
    corner_dirs: list[np.ndarray],
    overlap_mm: float = 0.0,
    blend_mm: float = 0.0,
) -> Waypoints:
    """A closed loop through ``corners`` (side k runs from corner k to corner k+1), sprayed along
    ``face_dirs[k]`` on side k and along ``corner_dirs[k]`` at corner k.

    Outer (convex) corners: ``blend_mm=0``, the deposit point stops on the edge while the gun
    swings around it. Inner (concave) corners: ``blend_mm>0``, the gun points into the corner
    there and turns to the face direction over the first and last ``blend_mm`` of each side, so
    the nozzle never comes close to the neighbouring face. The loop ends ``overlap_mm`` past
    its start so that the seam is painted twice rather than not at all.
    """
    n = len(corners)
    wp = Waypoints.new()

    def at_corner(k: int) -> None:
        c = corners[k % n]
        if blend_mm > 0:
            wp.add(c, corner_dirs[k % n])
            return
        into = (
            sweep(c, face_dirs[k - 1], corner_dirs[k % n], 2)
            if k > 0
            else np.atleast_2d(corner_dirs[0])
        )
        dirs = np.concatenate([into, sweep(c, corner_dirs[k % n], face_dirs[k % n], 2)[1:]])
        wp.add(np.repeat(c[None], len(dirs), 0), dirs)

    for k in range(n):
        a, b = corners[k], corners[(k + 1) % n]
        at_corner(k)
        u = b - a
        length = float(np.linalg.norm(u))
        u = u / length
        if blend_mm > 0:
            bl = min(blend_mm, length / 3)
            wp.add(np.stack([a + bl * u, b - bl * u]), face_dirs[k])
        else:
            wp.add(b, face_dirs[k])
    at_corner(n)
    if overlap_mm > 0:
        a, b = corners[0], corners[1]
        length = float(np.linalg.norm(b - a))
        step = min(overlap_mm, 0.5 * length)
        bl = min(blend_mm, length / 3)
        if blend_mm > 0 and step > bl:
            wp.add(a + bl * (b - a) / length, face_dirs[0])
        wp.add(a + step * (b - a) / length, face_dirs[0])
    return wp
