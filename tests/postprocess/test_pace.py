"""Area pacing (``paintnet.postprocess.pace``): the serving weights against a brute-force loop,
the invariants (paths, strokes, end poses and interval count kept), and that poses crowd where
a stretch of path serves more area."""

from __future__ import annotations

import numpy as np
import pytest

from paintnet.errors import InputError
from paintnet.postprocess.pace import (
    DIRECTION_WEIGHT_MM,
    MAX_SPEEDUP,
    SMOOTH_MM,
    SPACING_MM,
    pace_by_area,
    serving_weights,
)
from paintnet.program import Program


def _strip(widths: tuple[float, float], step: float = 10.0):
    """A flat strip z = 0 along x in [0, 1000]: half-width ``widths[0]`` for x < 500, then
    ``widths[1]``; outward normals +z, one vertex per ``step``² of area."""
    pts = []
    for x in np.arange(step / 2, 1000, step):
        w = widths[0] if x < 500 else widths[1]
        for y in np.arange(-w + step / 2, w, step):
            pts.append((x, y, 0.0))
    p = np.asarray(pts)
    return p, np.tile([0.0, 0.0, 1.0], (len(p), 1)), np.full(len(p), step * step)


def _line(n: int, x0: float = 0.0, x1: float = 1000.0) -> np.ndarray:
    """A straight stroke along x at z = 0, spraying down (-z), poses evenly spaced."""
    s = np.zeros((n, 6))
    s[:, 0] = np.linspace(x0, x1, n)
    s[:, 5] = -1.0
    return s


def _slow_weights(fine, pts, normals, areas, reach, w_dir):
    out = np.zeros(len(fine))
    d = fine[:, 3:] / np.linalg.norm(fine[:, 3:], axis=1, keepdims=True)
    for v, n, a in zip(pts, normals, areas, strict=True):
        dist = np.sqrt(((fine[:, :3] - v) ** 2).sum(1) + (w_dir**2) * ((d + n) ** 2).sum(1))
        j = int(np.argmin(dist))
        if dist[j] <= reach:
            out[j] += a
    return out


def test_serving_weights_equal_a_brute_force_loop():
    rng = np.random.default_rng(0)
    fine = np.concatenate([rng.uniform(-100, 100, (40, 3)), rng.normal(size=(40, 3))], axis=1)
    pts = rng.uniform(-120, 120, (300, 3))
    normals = rng.normal(size=(300, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    areas = rng.uniform(1, 5, 300)
    for reach, w_dir in ((60.0, 0.0), (150.0, 200.0), (1e6, 50.0)):
        fast = serving_weights(fine, pts, normals, areas, reach, w_dir)
        assert fast == pytest.approx(_slow_weights(fine, pts, normals, areas, reach, w_dir))
    assert serving_weights(fine[:0], pts, normals, areas, 10.0).shape == (0,)


def test_pacing_keeps_paths_strokes_ends_and_intervals():
    pts, normals, areas = _strip((100, 200))
    bent = _line(37)
    bent[20:, 1] = np.linspace(0, 300, 17)  # a kink: the path turns at pose 19
    program = Program.from_strokes([_line(51), bent, _line(1)], [7, 3, 5])
    paced = pace_by_area(program, pts, normals, areas, reach_mm=1e4)
    assert paced.stroke_ids.tolist() == [7, 3, 5]
    assert paced.stroke_lengths.sum() == program.stroke_lengths.sum()
    assert paced.num_strokes == program.num_strokes
    for a, b in zip(program.strokes(), paced.strokes(), strict=True):
        assert np.allclose(a[[0, -1]], b[[0, -1]])
        # every paced deposit point lies on the original polyline
        for p in b[:, :3]:
            seg_a, seg_b = a[:-1, :3], a[1:, :3]
            t = np.clip(((p - seg_a) * (seg_b - seg_a)).sum(1) / np.maximum(
                ((seg_b - seg_a) ** 2).sum(1), 1e-12), 0, 1)  # fmt: skip
            near = seg_a + t[:, None] * (seg_b - seg_a) if len(a) > 1 else a[:, :3]
            assert np.min(np.linalg.norm(near - p, axis=1)) < 1e-6
        assert np.allclose(np.linalg.norm(b[:, 3:], axis=1), 1.0)


def test_poses_crowd_where_the_path_serves_more_area():
    """Twice the strip's width on the second half: twice the time there, so under per-pose
    timing about two thirds of the intervals lie beyond x = 500."""
    pts, normals, areas = _strip((100, 200))
    paced = pace_by_area(Program.from_strokes([_line(301)]), pts, normals, areas, reach_mm=1e4)
    mid = 0.5 * (paced.poses[1:, 0] + paced.poses[:-1, 0])
    assert np.mean(mid >= 500) == pytest.approx(2 / 3, abs=0.03)
    # a uniform strip keeps the spacing even
    pts, normals, areas = _strip((150, 150))
    even = pace_by_area(Program.from_strokes([_line(301)]), pts, normals, areas, reach_mm=1e4)
    mid = 0.5 * (even.poses[1:, 0] + even.poses[:-1, 0])
    inner = np.diff(even.poses[:, 0])[(mid > 100) & (mid < 900)]  # the ends serve half-slabs
    assert inner == pytest.approx(np.full(len(inner), inner.mean()), rel=0.1)


def test_a_stretch_over_nothing_is_crossed_at_most_max_speedup_faster():
    """The stroke runs 500 mm past the strip's end: there it serves no area and gets the floor,
    the mean interval weight / max_speedup; the mean is over the whole stroke, two thirds of
    which serves the strip, so the gun crosses the rest 1.5 × max_speedup faster."""
    pts, normals, areas = _strip((100, 100))
    stroke = _line(301, 0.0, 1500.0)
    for speedup in (2.0, 4.0):
        paced = pace_by_area(
            Program.from_strokes([stroke]), pts, normals, areas, reach_mm=150.0,
            max_speedup=speedup,
        )  # fmt: skip
        step = np.diff(paced.poses[:, 0])
        x = 0.5 * (paced.poses[1:, 0] + paced.poses[:-1, 0])
        on, off = step[x < 900].mean(), step[x > 1100].mean()
        assert off / on == pytest.approx(1.5 * speedup, rel=0.1)


def test_surface_facing_away_serves_nothing():
    """A gun spraying up (+z) does not face a surface whose normal is +z (that gun would have
    to be below it): with a direction weight, the strip serves only the downward pose."""
    pts, normals, areas = _strip((50, 50))
    down, up = _line(2, 400, 600), _line(2, 400, 600)
    up[:, 5] = 1.0
    w = serving_weights(np.concatenate([down, up]), pts, normals, areas, 400.0, 200.0)
    assert w[:2].sum() > 0 and w[2:].sum() == 0
    alone = serving_weights(up, pts, normals, areas, 300.0, 200.0)  # 400 mm off in direction
    assert alone.sum() == 0


def test_bad_parameters_are_input_errors():
    pts, normals, areas = _strip((50, 50))
    prog = Program.from_strokes([_line(5)])
    with pytest.raises(InputError, match="reach_mm"):
        pace_by_area(prog, pts, normals, areas, reach_mm=0.0)
    with pytest.raises(InputError, match="max_speedup"):
        pace_by_area(prog, pts, normals, areas, reach_mm=10.0, max_speedup=0.5)
    # nothing movable: returned as is
    single = Program.from_strokes([_line(1)])
    assert pace_by_area(single, pts, normals, areas, reach_mm=10.0) is single


def _slow_pace(program, pts, normals, areas, reach):
    """The obvious per-stroke version of :func:`pace_by_area`: every step a loop over strokes."""
    from scipy.ndimage import gaussian_filter1d

    strokes = program.strokes()
    movable = [k for k, st in enumerate(strokes) if len(st) >= 2]
    fine, arcs = [], []
    for k in movable:
        st = strokes[k]
        arc = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(st[:, :3], axis=0), axis=1))])
        q = np.linspace(0, arc[-1], int(np.ceil(arc[-1] / SPACING_MM)) + 1)
        f = np.stack([np.interp(q, arc, st[:, i]) for i in range(6)], axis=1)
        f[:, 3:] /= np.linalg.norm(f[:, 3:], axis=1, keepdims=True)
        fine.append(f)
        arcs.append((arc, q))
    w_all = _slow_weights(np.concatenate(fine), pts, normals, areas, reach, DIRECTION_WEIGHT_MM)
    sigma = SMOOTH_MM / SPACING_MM
    per, at = [], 0
    for f in fine:
        w = w_all[at : at + len(f)]
        at += len(f)
        num = gaussian_filter1d(w, sigma, mode="constant", truncate=4.0)
        den = gaussian_filter1d(np.ones(len(w)), sigma, mode="constant", truncate=4.0)
        w = num / den
        per.append(0.5 * (w[1:] + w[:-1]))
    mean = np.concatenate(per).mean()
    per = [np.maximum(w, mean / MAX_SPEEDUP) for w in per]
    totals = np.array([w.sum() for w in per])
    n = sum(len(strokes[k]) - 1 for k in movable)
    quota = (n - len(movable)) * totals / totals.sum()
    counts = 1 + np.floor(quota).astype(int)
    for j in np.argsort(-(quota - np.floor(quota)), kind="stable")[: n - counts.sum()]:
        counts[j] += 1
    out = list(strokes)
    for j, k in enumerate(movable):
        (arc, q), cum = arcs[j], np.concatenate([[0], np.cumsum(per[j])])
        a = np.interp(np.linspace(0, cum[-1], counts[j] + 1), cum, q)
        st = strokes[k]
        p = np.stack([np.interp(a, arc, st[:, i]) for i in range(6)], axis=1)
        p[:, 3:] /= np.linalg.norm(p[:, 3:], axis=1, keepdims=True)
        p[[0, -1]] = st[[0, -1]]
        out[k] = p
    return Program.from_strokes(out, list(program.stroke_ids))


def test_pacing_equals_the_per_stroke_loop():
    """The vectorised pacing (all strokes on one arc axis) against the obvious loop, on a
    program of many short and a few long, bent strokes over a strip of uneven width."""
    rng = np.random.default_rng(1)
    pts, normals, areas = _strip((80, 220), step=15.0)
    strokes = []
    for _ in range(12):
        n = int(rng.integers(2, 40))
        st = _line(n, *sorted(rng.uniform(-100, 1100, 2)))
        st[:, 1] = rng.uniform(-200, 200) + np.cumsum(rng.normal(0, 5, n))
        strokes.append(st)
    program = Program.from_strokes(strokes + [_line(1)])
    fast = pace_by_area(program, pts, normals, areas, reach_mm=250.0)
    slow = _slow_pace(program, pts, normals, areas, 250.0)
    assert fast.stroke_lengths.tolist() == slow.stroke_lengths.tolist()
    assert fast.poses == pytest.approx(slow.poses, abs=1e-6)
