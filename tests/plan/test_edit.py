"""The plan edits its sketch: pieces with their own speeds, joined passes, the sketch's order."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from paintnet.program import Program, Timing
from paintnet.sim import SprayParams, paintable_mask, simulate_thickness


def _line(x0, x1, y, z=120.0, step=10.0, d=(0.0, 0.0, -1.0)):
    x = np.arange(x0, x1 + 1e-9, step) if x1 >= x0 else np.arange(x0, x1 - 1e-9, -step)
    p = np.stack([x, np.full_like(x, y), np.full_like(x, z)], 1)
    return np.concatenate([p, np.tile(np.asarray(d, float), (len(x), 1))], 1)


def test_pieces_partition_every_interval_once_and_carry_speeds(rng):
    from paintnet.plan.pieces import cut_pieces, reverse_pose_speeds

    strokes = [_line(0, 430, 0), _line(0, 60, 50), _line(0, 1000, 100, step=7.0)]
    pc = cut_pieces(strokes, 100.0)
    for k, s in enumerate(strokes):
        mine = np.flatnonzero(pc.stroke == k)
        assert pc.start[mine[0]] == 0 and pc.stop[mine[-1]] == len(s) - 1
        np.testing.assert_array_equal(pc.start[mine[1:]], pc.stop[mine[:-1]])  # share a pose
        assert (pc.stop[mine] > pc.start[mine]).all()
        pieces = [pc.poses(strokes)[j] for j in mine]
        lengths = [np.linalg.norm(np.diff(p[:, :3], axis=0), axis=1).sum() for p in pieces]
        total = np.linalg.norm(np.diff(s[:, :3], axis=0), axis=1).sum()
        assert sum(lengths) == pytest.approx(total)
    assert sum(pc.stroke == 1) == 1  # 60 mm: one piece
    # links join consecutive pieces of a stroke only
    assert (pc.stroke[pc.links[:, 0]] == pc.stroke[pc.links[:, 1]]).all()
    assert len(pc.links) == pc.num_pieces - len(strokes)
    # per-piece speeds to per-pose speeds: the time of each stroke is the pieces' time
    v = rng.uniform(100, 1000, pc.num_pieces)
    speeds = pc.pose_speeds(strokes, v)
    prog = Program.from_strokes(strokes)
    t = Timing.per_pose_speed(np.concatenate(speeds).tolist())
    piece_time = sum(
        np.linalg.norm(np.diff(p[:, :3], axis=0), axis=1).sum() / vi
        for p, vi in zip(pc.poses(strokes), v, strict=True)
    )
    assert t.spray_time_s(prog) == pytest.approx(piece_time)
    # run backwards: the same time, interval by interval
    rev = Program.from_strokes([s[::-1] for s in strokes])
    t_rev = Timing.per_pose_speed(np.concatenate([reverse_pose_speeds(x) for x in speeds]).tolist())
    np.testing.assert_allclose(
        np.sort(t_rev.interval_durations_s(rev)), np.sort(t.interval_durations_s(prog))
    )


def test_link_rows_hold_the_speed_ratio():
    from paintnet.plan.pieces import link_rows

    rows = link_rows(np.array([[0, 1], [1, 2]]), 3, 1.2).toarray()
    ok = np.array([1.0, 1.1, 1.3])  # 1.1/1.0 and 1.3/1.1 within 1.2
    bad = np.array([1.0, 1.3, 1.3])
    assert (rows @ ok <= 1e-12).all() and (rows @ bad > 0).any()
    assert (rows @ np.zeros(3) <= 0).all()  # a dropped stroke: all pieces at 0


def test_film_operator_of_pieces_matches_the_simulator_under_per_pose_speeds(box, surface, rng):
    from paintnet.plan.film import FilmOperator
    from paintnet.plan.pieces import cut_pieces

    params = SprayParams()
    strokes = [_line(-250, 250, -100, 120), _line(250, -250, 0, 120), _line(-250, 250, 100, 120)]
    pc = cut_pieces(strokes, 100.0)
    sf = FilmOperator(surface, params).stroke_films(Program.from_strokes(pc.poses(strokes)))
    v = rng.uniform(200, 800, pc.num_pieces)
    film_op = sf.film_um(v)
    timing = Timing.per_pose_speed(np.concatenate(pc.pose_speeds(strokes, v)).tolist())
    film = simulate_thickness(surface, Program.from_strokes(strokes), params, timing)
    # pieces are sampled on their own (cells restart at each piece): a rounding at the joints
    assert np.abs(film - film_op).max() <= 0.01 * film.max()
    np.testing.assert_allclose(film.sum(), film_op.sum(), rtol=1e-3)


def test_join_makes_serpentines_of_bands_and_never_joins_two_sketch_strokes():
    from paintnet.plan.join import join_strokes

    bands = [_line(-300, 300, y) for y in (-140, -70, 0, 70, 140)]
    bands[1] = bands[1][::-1]  # any running direction
    speeds = [np.full(len(b), 400.0) for b in bands]
    always = lambda p, d: np.ones(len(p), dtype=bool)  # noqa: E731
    chains = join_strokes(bands, speeds, np.ones(5, bool), always, 105.0, 20.0, 1000.0)
    assert len(chains) == 1
    c = chains[0]
    assert len(c.poses) > sum(len(b) for b in bands)  # the turns
    step = np.linalg.norm(np.diff(c.poses[:, :3], axis=0), axis=1)
    assert step.max() <= 20.0 + 1e-9  # no jump
    assert len(c.speeds) == len(c.poses) and not c.from_sketch.any()
    # every band's poses are in the chain, in order or reversed
    for b in bands:
        hit = [np.flatnonzero(np.all(np.isclose(c.poses, p), axis=1)) for p in b]
        assert all(len(h) == 1 for h in hit)
        idx = np.concatenate(hit)
        assert np.all(np.diff(idx) == 1) or np.all(np.diff(idx) == -1)
    # the turns go out beyond the bands' ends
    assert np.abs(c.poses[:, 0]).max() > 300.0 + 40.0
    # two sketch strokes are left apart; an added band continues one of them
    sk = join_strokes(bands[:2], speeds[:2], np.zeros(2, bool), always, 105.0, 20.0, 1000.0)
    assert len(sk) == 2
    mixed = join_strokes(bands[:3], speeds[:3], np.array([False, True, False]), always,
                         105.0, 20.0, 1000.0)  # fmt: skip
    assert len(mixed) == 2 and sum(c.has_sketch for c in mixed) == 2
    # pieces of one sketch stroke (cut where refine dropped poses) join up again, forwards
    a, b = _line(-300, -20, 0), _line(20, 300, 0)
    sv = [np.full(len(a), 400.0), np.full(len(b), 400.0)]
    one = join_strokes([a, b], sv, np.zeros(2, bool), always, 105.0, 20.0, 1000.0,
                       source_ids=np.array([3, 3]))  # fmt: skip
    assert len(one) == 1 and one[0].from_sketch.sum() == len(a) + len(b)
    two = join_strokes([a, b], sv, np.zeros(2, bool), always, 105.0, 20.0, 1000.0,
                       source_ids=np.array([3, 4]))  # fmt: skip
    assert len(two) == 2
    # a connection that is not clear is not made
    never = lambda p, d: np.zeros(len(p), dtype=bool)  # noqa: E731
    assert len(join_strokes(bands, speeds, np.ones(5, bool), never, 105.0, 20.0, 1000.0)) == 5


def test_insert_tour_keeps_the_sketch_order_and_inserts_at_the_cheapest_gap(rng):
    from paintnet.plan.order import insert_tour, tour_length_mm

    strokes = []
    for _ in range(7):
        a = rng.uniform(-500, 500, 3)
        b = a + rng.uniform(-200, 200, 3)
        t = np.linspace(0, 1, 5)[:, None]
        strokes.append(np.concatenate([a + t * (b - a), np.tile([0.0, 0.0, -1.0], (5, 1))], 1))
    order, flip = insert_tour(strokes, 4)
    fixed = [k for k in order if k < 4]
    assert fixed == [0, 1, 2, 3] and not any(f for k, f in zip(order, flip) if k < 4)
    assert sorted(order) == list(range(7))
    # one added stroke: the insertion is the best of every gap and orientation (brute force)
    order1, flip1 = insert_tour(strokes[:5], 4)
    best = min(
        tour_length_mm(strokes[:5], o, f)
        for g, fl in itertools.product(range(5), (False, True))
        for o, f in [([0, 1, 2, 3][:g] + [4] + [0, 1, 2, 3][g:], [False] * g + [fl] + [False] * (4 - g))]
    )  # fmt: skip
    assert tour_length_mm(strokes[:5], order1, flip1) == pytest.approx(best)


def test_plan_gives_an_expert_sketch_back_and_levels_it(box, surface):
    """A serpentine 'expert' covering the top face: the plan keeps every pose, its order and
    its strokes, adds nothing there, and re-times it along the strokes."""
    from paintnet.plan import PlanConfig, plan_part
    from paintnet.plan.style import program_pcd

    top = []
    for k, y in enumerate(np.arange(-180.0, 181.0, 60.0)):
        line = _line(-250, 250, y, 120.0, step=2.0)
        line = line if k % 2 == 0 else line[::-1]
        if k % 4 != 0:  # a turn 2 mm a pose from the last pass (two strokes of 4 and 3 passes)
            turn = np.tile(top[-1][-1], (29, 1))
            turn[:, 1] += np.arange(2.0, 59.0, 2.0)
            top.append(turn)
        top.append(line)
    expert = Program.from_strokes([np.concatenate(top[:7]), np.concatenate(top[7:])])
    res = plan_part(box, None, "box", PlanConfig(baseline=False), sketch=expert)
    ours = res.program.poses[res.pose_from_sketch]
    assert ours.shape == expert.poses.shape  # pose for pose, in order; the square corners of
    np.testing.assert_allclose(ours, expert.poses, atol=1.5)  # the turns rounded by smoothing
    first = res.program.stroke_index[res.pose_from_sketch]
    assert len(np.unique(first)) == 2  # still two strokes
    kept = Program.from_strokes(np.split(ours, [len(np.concatenate(top[:7]))]))
    assert program_pcd(kept, expert, np.asarray(box.vertices)) < 0.01
    assert res.metrics["final"]["paintable_above_target_percent"] >= 99.0
    v = np.asarray(res.timing.pose_speeds_mm_s)[res.pose_from_sketch]
    assert v.max() > 1.05 * v.min()  # speeds vary along the expert's strokes
    paintable = paintable_mask(surface, SprayParams().standoff_mm)
    assert paintable.any()
