"""Turning a program into timed gun positions at a fixed arc-length step.

Each stroke is treated as a polyline through its deposit points, travelled as its
:class:`~paintnet.program.Timing` says (default: constant ``gun_speed_mm_s``; per-pose timing moves
from pose to pose in ``seconds_per_pose``, so each interval has the speed its length implies). It
is re-sampled at ``n = ceil(L / step_mm)`` equal arc-length cells and one gun position is placed
at the middle of each (midpoint rule), held for the time the timing spends on that cell (travel
time is linear in arc length inside each pose interval, so every interval keeps its time exactly;
at constant speed this is ``(L/n) / speed``). The spray direction is interpolated linearly
between the two neighbouring poses and re-normalised. The film therefore depends on the path and
its timing, not on how densely it was sampled. A stroke of a single pose is held at its pose for
``dwell_s``; a zero-length interval that the timing gives time (the deposit point pausing while
the gun swings, repeated poses under per-pose timing) is held at its point for that time.

Unordered predicted segments are simulated by making each segment its own stroke
(:func:`segments_program`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from paintnet.errors import InputError
from paintnet.geometry.poses import unit_rows
from paintnet.program import Program, Timing
from paintnet.sim.params import SprayParams


@dataclass(frozen=True)
class GunSamples:
    """Timed gun positions: deposit points ``(K, 3)`` mm, unit directions ``(K, 3)``, ``dt_s`` ``(K,)``."""

    points: np.ndarray
    directions: np.ndarray
    dt_s: np.ndarray

    def __len__(self) -> int:
        return len(self.dt_s)

    def nozzles(self, standoff_mm: float) -> np.ndarray:
        return self.points - standoff_mm * self.directions


def segments_program(segments: np.ndarray, num_segments: int | None = None) -> Program:
    """A program that executes each ``(L, 6)`` segment as its own stroke (predicted segments)."""
    seg = np.asarray(segments, dtype=np.float64)
    if seg.ndim != 3 or seg.shape[-1] != 6:
        raise ValueError(f"segments must be (S, L, 6), got {seg.shape}")
    n = len(seg) if num_segments is None else int(num_segments)
    return Program.from_strokes(list(seg[:n]))


def _interval_at(cum: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Index ``j`` of the pose interval ``[cum[j], cum[j+1]]`` holding arc length ``s``."""
    return np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(cum) - 2)


def _travel_time(cum: np.ndarray, cum_t: np.ndarray, pace: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Time at arc length ``s``: linear in ``s`` inside each pose interval."""
    j = _interval_at(cum, s)
    return cum_t[j] + (s - cum[j]) * pace[j]


def gun_samples(program: Program, params: SprayParams, timing: Timing | None = None) -> GunSamples:
    """Timed gun positions of a whole program (vectorised over strokes).

    ``timing`` None means constant speed at ``params.gun_speed_mm_s``.
    """
    poses = program.poses
    if len(poses) == 0:
        z = np.zeros((0, 3))
        return GunSamples(z, z.copy(), np.zeros(0))
    if not np.isfinite(poses).all():
        raise InputError("program has NaN or infinite pose values")
    if (np.linalg.norm(poses[:, 3:], axis=1) < 1e-9).any():
        raise InputError("program has poses with a zero spray direction")
    pts, dirs = poses[:, :3], unit_rows(poses[:, 3:])
    si = program.stroke_index
    same = si[1:] == si[:-1]
    step_len = np.where(same, np.linalg.norm(np.diff(pts, axis=0), axis=1), 0.0)
    cum = np.concatenate([[0.0], np.cumsum(step_len)])  # flat across stroke boundaries
    timing = timing or Timing.constant_speed(params.gun_speed_mm_s)
    dur = timing.interval_durations_s(program)
    starts = program.stroke_starts
    ends = starts + program.stroke_lengths - 1
    length = cum[ends] - cum[starts]
    moving = length > 1e-9

    out_p, out_d, out_t = [], [], []
    # held strokes: no travel; held for their timed duration, or dwell_s when it has none
    held = starts[~moving]
    if len(held):
        cum_t = np.concatenate([[0.0], np.cumsum(dur)])
        held_t = (cum_t[ends] - cum_t[starts])[~moving]
        out_p.append(pts[held])
        out_d.append(dirs[held])
        out_t.append(np.where(held_t > 0, held_t, params.dwell_s))
    # zero-length intervals inside moving strokes that the timing gives time: held at their
    # point, spraying along the mean of the two directions (a gun swinging about an edge)
    pause = np.flatnonzero(same & (step_len <= 1e-9) & (dur > 0))
    pause = pause[moving[si[pause]]]
    if len(pause):
        mid = dirs[pause] + dirs[pause + 1]
        bad = np.linalg.norm(mid, axis=1) < 1e-9
        mid[bad] = dirs[pause[bad]]
        out_p.append(pts[pause])
        out_d.append(unit_rows(mid))
        out_t.append(dur[pause])
    if moving.any():
        L = length[moving]
        n = np.maximum(np.ceil(L / params.step_mm - 1e-9).astype(np.int64), 1)
        ds = L / n
        stroke_of = np.repeat(np.arange(len(L)), n)
        local = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
        s0 = cum[starts[moving]][stroke_of]
        s = s0 + (local + 0.5) * ds[stroke_of]
        j = _interval_at(cum, s)
        t = ((s - cum[j]) / np.where(step_len[j] > 0, step_len[j], 1.0))[:, None]
        p = pts[j] + t * (pts[j + 1] - pts[j])
        d = dirs[j] + t * (dirs[j + 1] - dirs[j])
        bad = np.linalg.norm(d, axis=1) < 1e-9  # antipodal neighbours: keep the earlier one
        d[bad] = dirs[j[bad]]
        out_p.append(p)
        out_d.append(unit_rows(d))
        # Each sample holds the time the timing spends on its arc-length cell: the travel time
        # T(s) is piecewise linear in arc length (pose times at the pose arc lengths), so a
        # stroke whose pose spacing varies under per-pose timing keeps every interval's time
        # exactly; at constant speed this is (L/n) / speed.
        moved = np.where(step_len > 1e-9, dur, 0.0)
        cum_t = np.concatenate([[0.0], np.cumsum(moved)])
        pace = moved / np.where(step_len > 1e-9, step_len, 1.0)
        half = 0.5 * ds[stroke_of]
        lo = np.maximum(s - half, s0)
        hi = s + half
        out_t.append(_travel_time(cum, cum_t, pace, hi) - _travel_time(cum, cum_t, pace, lo))
    return GunSamples(np.concatenate(out_p), np.concatenate(out_d), np.concatenate(out_t))
