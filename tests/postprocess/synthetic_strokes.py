"""Expert-like synthetic strokes for the concatenation tests and benchmark.

Rasters with turnarounds, spirals and open loops with sharp 90° corners, sampled densely like real
PaintNet programs (a pose every 4 ms at the gun speed), then resampled time-uniformly to a fixed
pose count as the dataset does, since τ is measured in normalised units per resampled pose.
"""

from __future__ import annotations

import numpy as np

from paintnet.conventions import GUN_SPEED_MM_S, SAMPLE_DT_S
from paintnet.data.preprocess import resample_time_uniform
from paintnet.data.segments import make_segments
from paintnet.geometry.normalize import Normalization
from paintnet.postprocess.concatenate import link_costs, link_features
from paintnet.program import Program

SCALE_MM = 900.0


def _dense(path_xyz: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """Resample a polyline (with per-vertex directions) to one pose per 4 ms at gun speed."""
    seg = np.linalg.norm(np.diff(path_xyz, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    t = np.arange(0.0, s[-1], GUN_SPEED_MM_S * SAMPLE_DT_S)
    p = np.stack([np.interp(t, s, path_xyz[:, i]) for i in range(3)], axis=1)
    d = np.stack([np.interp(t, s, dirs[:, i]) for i in range(3)], axis=1)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return np.concatenate([p, d], axis=1)


def _frame(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A random orthonormal frame and origin for one stroke."""
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q, rng.uniform(-700, 700, size=3)


def raster(rng: np.random.Generator) -> np.ndarray:
    """Boustrophedon passes joined by tight U-turns, gun along the frame's −z, tilted in travel."""
    passes, length, spacing = int(rng.integers(3, 6)), rng.uniform(300, 600), 100.0
    pts, dirs = [], []
    for k in range(passes):
        xs = np.linspace(0, length, 40)
        sign = 1 if k % 2 == 0 else -1
        xs = xs if sign > 0 else xs[::-1]
        pts.append(np.stack([xs, np.full(40, k * spacing), np.zeros(40)], axis=1))
        dirs.append(np.tile([0.2 * sign, 0.0, -1.0], (40, 1)))
    r, o = _frame(rng)
    return _dense(np.concatenate(pts) @ r.T + o, np.concatenate(dirs) @ r.T)


def spiral(rng: np.random.Generator) -> np.ndarray:
    """An Archimedean spiral, gun tilted towards the centre."""
    turns = rng.uniform(1.5, 3.0)
    th = np.linspace(0, 2 * np.pi * turns, 400)
    rad = 40 + 60 * th / (2 * np.pi)
    p = np.stack([rad * np.cos(th), rad * np.sin(th), np.zeros_like(th)], axis=1)
    d = np.stack([-0.3 * np.cos(th), -0.3 * np.sin(th), -np.ones_like(th)], axis=1)
    r, o = _frame(rng)
    return _dense(p @ r.T + o, d @ r.T)


def loop(rng: np.random.Generator) -> np.ndarray:
    """An open square loop with sharp corners; the gun turns 90° at each corner; a gap closes it."""
    side = rng.uniform(300, 500)
    corners = np.array([[0, 0], [side, 0], [side, side], [0, side], [0, 0.4 * side]])
    p = np.concatenate([corners, np.zeros((5, 1))], axis=1)
    inward = np.array([[0, 1, -1], [-1, 0, -1], [0, -1, -1], [1, 0, -1], [1, 0, -1]], float)
    # Directions switch at each corner: repeat each corner with the next edge's direction.
    pp = np.repeat(p, 2, axis=0)[1:-1]
    dd = np.repeat(inward[:-1], 2, axis=0)
    r, o = _frame(rng)
    return _dense(pp @ r.T + o, dd @ r.T)


SHAPES = (raster, spiral, loop)


def covered_strokes(segments: np.ndarray, seg_stroke: np.ndarray) -> list[np.ndarray]:
    """The poses of each stroke that its (overlap-1) segments cover, in order."""
    out = []
    for s in np.unique(seg_stroke):
        segs = segments[seg_stroke == s]
        out.append(np.concatenate([segs[0], *[g[1:] for g in segs[1:]]]))
    return out


def cross_stroke_min_cost(segments: np.ndarray, seg_stroke: np.ndarray) -> float:
    """Smallest link cost from a segment to a segment of a *different* stroke."""
    end, start = link_features(segments)
    c = link_costs(end[:, None], start[None])
    c[seg_stroke[:, None] == seg_stroke[None, :]] = np.inf
    return float(c.min())


def expert_segments(
    seed: int, traj_points: int = 2000, tau: float = 0.15, shapes=SHAPES, n_strokes: int = 5
) -> tuple[np.ndarray, np.ndarray, Normalization]:
    """Normalised λ=4/overlap-1 segments of a random expert-like program and their stroke index.

    Strokes are redrawn until no segment links to another stroke below ``tau`` (strokes whose ends
    touch are *meant* to be chained by the paper's rule; the rebuild test needs separated ones).
    """
    rng = np.random.default_rng(seed)
    norm = Normalization((0.0, 0.0, 0.0), SCALE_MM)
    for _ in range(200):
        strokes = [shapes[int(rng.integers(len(shapes)))](rng) for _ in range(n_strokes)]
        prog = Program.from_strokes(strokes)
        poses, index = resample_time_uniform(prog.poses, prog.stroke_index, traj_points)
        segset = make_segments(norm.poses_to_model(poses), index, 4, 1)
        if cross_stroke_min_cost(segset.segments, segset.stroke_index) >= tau:
            return segset.segments, segset.stroke_index, norm
    raise RuntimeError("could not draw separated strokes")
