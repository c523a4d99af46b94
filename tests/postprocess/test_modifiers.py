"""Stroke modifiers: purity, invariants, and small hand-checked cases."""

from __future__ import annotations

from functools import partial

import numpy as np

from paintnet.postprocess.modifiers import (
    approach_retract_poses,
    build_modifiers,
    compose,
    drop_short_strokes,
    gun_off_travel_mm,
    order_strokes,
    resample_stroke,
    resample_strokes,
    smooth_strokes,
)
from paintnet.program import Program


def _line(x0: float, x1: float, n: int, y: float = 0.0, d=(0.0, 0.0, -1.0)) -> np.ndarray:
    x = np.linspace(x0, x1, n)
    return np.column_stack([x, np.full(n, y), np.zeros(n), np.tile(d, (n, 1))])


def _wiggly(rng: np.random.Generator, n: int = 50) -> np.ndarray:
    p = np.cumsum(rng.normal(size=(n, 3)) * 5 + [10, 0, 0], axis=0)
    d = rng.normal(size=(n, 3)) * 0.2 + [0, 0, -1]
    return np.column_stack([p, d / np.linalg.norm(d, axis=1, keepdims=True)])


def test_drop_short_keeps_long_strokes_and_ids():
    prog = Program.from_strokes([_line(0, 10, 3), _line(0, 500, 10), _line(0, 40, 2)], [7, 8, 9])
    out = drop_short_strokes(prog, min_length_mm=50)
    assert list(out.stroke_ids) == [8]
    np.testing.assert_array_equal(out.poses, prog.strokes()[1])
    assert drop_short_strokes(prog, 1e6).num_strokes == 0


def test_resample_spacing_endpoints_and_unit_directions():
    rng = np.random.default_rng(0)
    s = _wiggly(rng)
    r = resample_stroke(s, 7.0)
    gaps = np.linalg.norm(np.diff(r[:, :3], axis=0), axis=1)
    assert gaps.max() <= 7.0 + 1e-9  # chords never exceed the arc-length step
    np.testing.assert_allclose(r[[0, -1]], s[[0, -1]], atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(r[:, 3:], axis=1), 1.0)
    # On a straight line the spacing is exact and uniform.
    line = resample_stroke(_line(0, 100, 3), 10.0)
    np.testing.assert_allclose(np.diff(line[:, 0]), 10.0)


def test_smooth_renormalises_directions_and_keeps_ends():
    rng = np.random.default_rng(1)
    prog = Program.from_strokes([_wiggly(rng), _wiggly(rng, 2)])
    out = smooth_strokes(prog, sigma_poses=3.0)
    np.testing.assert_allclose(np.linalg.norm(out.poses[:, 3:], axis=1), 1.0)
    a, b = prog.strokes()[0], out.strokes()[0]
    np.testing.assert_array_equal(b[[0, -1]], a[[0, -1]])
    # Smoothing reduces the second difference (roughness) of the path.
    assert np.abs(np.diff(b[:, :3], 2, axis=0)).sum() < np.abs(np.diff(a[:, :3], 2, axis=0)).sum()
    np.testing.assert_array_equal(out.strokes()[1], prog.strokes()[1])  # too short to smooth


def test_order_strokes_never_increases_travel_on_a_shuffled_raster():
    rng = np.random.default_rng(2)
    passes = [_line(0, 1000, 20, y=100 * k) for k in range(8)]
    shuffled = [passes[i][:: (1 if rng.random() < 0.5 else -1)] for i in rng.permutation(8)]
    prog = Program.from_strokes(shuffled, list(range(10, 18)))
    out = order_strokes(prog, start_mm=np.array([0.0, 0.0, 0.0]))
    assert gun_off_travel_mm(out) < gun_off_travel_mm(prog)
    assert gun_off_travel_mm(out) == np.float64(7 * 100.0)  # the boustrophedon tour
    assert sorted(out.stroke_ids.tolist()) == list(range(10, 18))
    # Same poses, possibly reversed strokes.
    got = sorted(tuple(np.round(np.sort(s[:, 0]), 6)) for s in out.strokes())
    exp = sorted(tuple(np.round(np.sort(s[:, 0]), 6)) for s in prog.strokes())
    assert got == exp
    no_rev = order_strokes(prog, allow_reverse=False)
    for s in no_rev.strokes():
        assert any(np.array_equal(s, t) for t in prog.strokes())


def test_approach_retract_back_off_along_the_spray_axis():
    prog = Program.from_strokes([_line(0, 100, 5), _line(0, 100, 5, d=(1.0, 0.0, 0.0))])
    app, ret = approach_retract_poses(prog, clearance_mm=50.0)
    np.testing.assert_allclose(app[0], [0, 0, 50, 0, 0, -1])
    np.testing.assert_allclose(ret[0], [100, 0, 50, 0, 0, -1])
    np.testing.assert_allclose(app[1], [-50, 0, 0, 1, 0, 0])


def test_compose_and_purity():
    rng = np.random.default_rng(3)
    prog = Program.from_strokes([_wiggly(rng), _line(0, 10, 3), _wiggly(rng)])
    before = prog.poses.copy()
    chain = compose(
        partial(drop_short_strokes, min_length_mm=50),
        partial(resample_strokes, spacing_mm=5),
        partial(smooth_strokes, sigma_poses=1.0),
        order_strokes,
    )
    a = chain(prog)
    b = build_modifiers(min_length_mm=50, spacing_mm=5, smooth_sigma_poses=1.0, order=True)(prog)
    np.testing.assert_array_equal(a.poses, b.poses)
    np.testing.assert_array_equal(prog.poses, before)
    assert a.num_strokes == 2
    assert compose()(prog) is prog
