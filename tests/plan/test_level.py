"""paintnet.plan.level: levelling the LP's film within a spray-time allowance."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy import sparse

from paintnet.plan.level import LevelObjective, film_cv, level_speeds
from paintnet.program import Program, Timing
from paintnet.sim import SprayParams, paintable_mask, prepare_surface


def _line_problem(rng, n_v=300, n_s=12):
    """Strokes as Gaussian footprints over a line of vertices, unevenly spaced, and the
    shortest-time multipliers that put the film at >= 1 everywhere (an LP solve)."""
    from scipy.optimize import linprog

    x = np.linspace(0.0, 1.0, n_v)
    centres = np.sort(rng.uniform(0.0, 1.0, n_s))
    cols = np.exp(-0.5 * ((x[:, None] - centres[None, :]) / 0.06) ** 2)
    A = sparse.csc_matrix(np.where(cols > 1e-3, cols, 0.0))
    lengths = rng.uniform(200.0, 800.0, n_s)
    areas = rng.uniform(0.5, 1.5, n_v)
    reach = np.asarray(A.sum(axis=1)).ravel() > 0.5
    res = linprog(lengths, A_ub=-A[reach], b_ub=-np.full(reach.sum(), 1.001),
                  bounds=[(0.4, 4.0)] * n_s, method="highs")  # fmt: skip
    assert res.status == 0
    return A, lengths, res.x, areas, reach


def test_film_cv_is_the_simulators(rng):
    from paintnet.sim.coverage import film_metrics

    f = np.where(rng.random(200) < 0.2, 0.0, rng.uniform(5, 30, 200))
    a = rng.uniform(0.1, 2.0, 200)
    assert film_cv(f, a) == pytest.approx(film_metrics(f, a, 1.0, 15.0)["film_cv"], rel=1e-12)


def test_objective_gradient_matches_finite_differences(rng):
    """The analytic gradient (fast) against central differences of the value (slow, obvious)."""
    A = sparse.random(60, 8, density=0.4, random_state=1, format="csc") * 5.0
    c = rng.uniform(0.5, 2.0, 8)
    w = rng.uniform(0.0, 1.0, 60)
    fw = np.where(rng.random(60) < 0.5, w, 0.0)
    fw /= fw.sum()
    ko = np.where(rng.random(60) < 0.2, 1.0, 0.0)
    y = rng.normal(0.0, 0.3, 8)
    f = A @ np.exp(y)
    # floor, time and keep-out limits set so that every penalty term is active
    obj = LevelObjective(A, c, w, fw, float(np.median(f)), 1.0, 0.8 * float(c @ np.exp(y)),
                         ko, 0.8 * float(ko @ f))  # fmt: skip
    _, g = obj(y)
    h = 1e-6
    num = np.array([(obj(y + h * e)[0] - obj(y - h * e)[0]) / (2 * h) for e in np.eye(8)])
    np.testing.assert_allclose(g, num, rtol=1e-4, atol=1e-6)


def test_levelling_lowers_cv_keeps_floor_bounds_and_time(rng):
    A, lengths, u, areas, targets = _line_problem(rng)
    f0 = A @ u
    x, st = level_speeds(A, lengths, u, areas, targets, 1.0, (0.4, 4.0), 400.0, 0.1)
    f = A @ x
    assert st.applied and st.film_cv_after < st.film_cv_before
    assert st.film_cv_after == pytest.approx(film_cv(f, areas))
    held = targets & (f0 >= 1.0)
    assert (f[held] >= 1.0).all()  # never below target where the LP had it at target
    assert (x >= 0.4 - 1e-12).all() and (x <= 4.0 + 1e-12).all()
    # the penalty leaves the allowance nearly exact; the repair LP may add a little
    assert (lengths @ x) <= 1.1 * (lengths @ u) * 1.01
    assert st.spray_time_ratio == pytest.approx((lengths @ x) / (lengths @ u))


def test_levelling_spends_at_least_the_extra_seconds_whatever_the_slack(rng):
    """``time_extra_s``: a small part's 1 % slack is a few milliseconds; the extra time is the
    budget then, and it levels further (the slack's budget stays the bound without it)."""
    A, lengths, u, areas, targets = _line_problem(rng)
    t0 = float(lengths @ u) / 400.0
    _, tight = level_speeds(A, lengths, u, areas, targets, 1.0, (0.4, 4.0), 400.0, 0.01)
    x, st = level_speeds(
        A, lengths, u, areas, targets, 1.0, (0.4, 4.0), 400.0, 0.01, time_extra_s=0.1 * t0
    )
    assert tight.spray_time_ratio <= 1.01 * 1.01
    assert st.applied and st.film_cv_after < tight.film_cv_after
    assert 1.01 * 1.01 < st.spray_time_ratio <= 1.1 * 1.01
    assert ((A @ x)[targets & (A @ u >= 1.0)] >= 1.0).all()


def test_levelling_off_or_without_room_returns_the_lp_speeds(rng):
    A, lengths, u, areas, targets = _line_problem(rng)
    x, st = level_speeds(A, lengths, u, areas, targets, 1.0, (0.4, 4.0), 400.0, 0.0)
    assert x is u and not st.applied and st.reason == "off"
    # a floor above any reachable film: nothing is held, nothing to level
    x, st = level_speeds(A, lengths, u, areas, targets, 1e6, (0.4, 4.0), 400.0, 0.1)
    assert x is u and not st.applied


def test_completion_levels_the_box_film_without_losing_coverage():
    from dataclasses import replace

    from paintnet.plan.complete import CompleteConfig, complete_coverage
    from paintnet.plan.film import FilmOperator
    from paintnet.planners.slicing import principal_axes

    box = trimesh.creation.box((300.0, 240.0, 120.0))
    params = SprayParams()
    surface = prepare_surface(box, params)
    targets = paintable_mask(surface, params.standoff_mm)
    op = FilmOperator(surface, params)
    axes = principal_axes(box)[1]
    cfg = CompleteConfig(rounds=1)
    off = complete_coverage(op, [], np.zeros(0, int), targets, axes,
                            replace(cfg, level_time_slack=0.0))  # fmt: skip
    on = complete_coverage(op, [], np.zeros(0, int), targets, axes, cfg)
    a, t = surface.vertex_areas, cfg.target_film_um
    assert off.level is not None and not off.level.applied
    assert on.level is not None and on.level.applied
    assert len(on.strokes) == len(off.strokes)  # the same strokes, re-timed
    assert film_cv(on.film_um, a) < film_cv(off.film_um, a)
    held = targets & (off.film_um >= t)
    assert (on.film_um[held] >= t).all()
    v = np.concatenate(on.pose_speeds_mm_s)
    assert cfg.min_speed_mm_s - 1e-6 <= v.min() and v.max() <= cfg.max_speed_mm_s + 1e-6
    for sv in on.pose_speeds_mm_s:  # levelling keeps the speed ratio along strokes
        r = sv[1:] / sv[:-1]
        assert np.maximum(r, 1 / r).max() <= cfg.speed_ratio * (1 + 2e-3)
    time = [c.timing().spray_time_s(Program.from_strokes(c.strokes)) for c in (off, on)]
    assert time[1] == pytest.approx(on.level.spray_time_ratio * time[0], rel=1e-6)
    # the budget: the slack, or at least level_min_extra_s more (this box's LP takes ~13 s)
    budget = max(1.0 + cfg.level_time_slack, 1.0 + cfg.level_min_extra_s / time[0])
    assert budget > 1.0 + cfg.level_time_slack
    assert on.level.spray_time_ratio <= budget + 0.01


def test_repair_holds_the_lp_film_where_the_floor_is_out_of_reach(rng):
    """A vertex the LP left between the target and the floor, reached only by a stroke already
    at its slowest speed: the floor is out of reach there, so the repair holds the LP's own film
    instead of failing (which left the LP's speeds unlevelled: window 0002, docs/PLANNING.md)."""
    A, lengths, u, areas, targets = _line_problem(rng)
    n_v, n_s = A.shape
    col = np.zeros((n_v + 1, 1))
    col[-1, 0] = 1.0005 / 4.0  # film 1.0005 at u_max = 4: above the target 1, below the floor
    A2 = sparse.hstack(
        [sparse.vstack([A, sparse.csc_matrix((1, n_s))]), sparse.csc_matrix(col)], format="csc"
    )
    u2, lengths2 = np.append(u, 4.0), np.append(lengths, 300.0)
    areas2, targets2 = np.append(areas, 1.0), np.append(targets, True)
    x, st = level_speeds(A2, lengths2, u2, areas2, targets2, 1.0, (0.4, 4.0), 400.0, 0.1)
    assert st.applied, st.reason
    f = A2 @ x
    held = targets2 & (A2 @ u2 >= 1.0)
    assert held[-1] and (f[held] >= 1.0).all()
    assert x[-1] == pytest.approx(4.0)


def test_retime_levels_within_the_allowance_and_keeps_every_stroke():
    """``retime`` keeps every stroke whole (no drop, no cut) and may level within a given
    spray-time allowance beyond the slack (the plan passes its sketch's own time)."""
    from paintnet.plan.complete import CompleteConfig, retime
    from paintnet.plan.film import FilmOperator
    from paintnet.planners import RasterConfig, plan_raster

    box = trimesh.creation.box((300.0, 240.0, 120.0))
    params = SprayParams()
    surface = prepare_surface(box, params)
    targets = paintable_mask(surface, params.standoff_mm)
    op = FilmOperator(surface, params)
    strokes = plan_raster(box, RasterConfig(link_passes=False)).strokes()
    cfg = CompleteConfig(level_min_extra_s=0.0)  # the slack alone, then the allowance
    speeds, film, level = retime(op, strokes, targets, cfg)
    assert len(speeds) == len(strokes)
    assert all(len(v) == len(s) for v, s in zip(speeds, strokes, strict=True))
    assert level is not None and level.spray_time_ratio <= 1.0 + cfg.level_time_slack + 0.01
    prog = Program.from_strokes(strokes)
    t_lp = Timing.per_pose_speed(np.concatenate(speeds).tolist()).spray_time_s(prog)
    t_lp /= level.spray_time_ratio if level.applied else 1.0
    more, film2, level2 = retime(op, strokes, targets, cfg, time_allowance_s=1.3 * t_lp)
    assert level2 is not None and level2.applied
    assert 1.0 + cfg.level_time_slack + 0.01 < level2.spray_time_ratio <= 1.3 + 0.01
    a = surface.vertex_areas
    assert film_cv(film2, a) < film_cv(film, a)
