"""The cell's run assignment (``placement.assign_runs``): the dynamic programme against a
brute-force enumeration of every assignment, and a serpentine that one station runs whole
staying on it."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from paintnet.robot.placement import LOST_POSE_S, assign_runs, change_seconds


def _cost(assign, share, lengths, stroke, change, switch_s, lost_pose_s) -> float:
    """The assignment's cost written out run by run (independent of the DP's recursion)."""
    total = 0.0
    for r, k in enumerate(assign):
        total += lost_pose_s * (1.0 - share[k, r]) * lengths[r]
        if r and assign[r - 1] != k:
            total += change[assign[r - 1], k]
            if stroke[r] == stroke[r - 1]:
                total += switch_s
    return total


@pytest.mark.parametrize("seed", range(40))
def test_the_dp_finds_the_cheapest_assignment_of_a_brute_force_enumeration(seed: int) -> None:
    rng = np.random.default_rng(seed)
    k_n, r_n = int(rng.integers(1, 5)), int(rng.integers(1, 7))
    lengths = rng.integers(1, 6, r_n).astype(float)
    # shares in whole poses of each run, many runs run whole by several stations (ties)
    share = np.round(rng.uniform(0.0, 1.4, (k_n, r_n)).clip(0, 1) * lengths) / lengths
    stroke = np.cumsum(rng.uniform(size=r_n) < 0.4)
    angles = rng.choice([0.0, 90.0, 180.0, 270.0], k_n)
    lifts = rng.choice([0.0, 300.0, -600.0], k_n)
    change = change_seconds(list(zip(angles, lifts, strict=True)))
    # a cheap pose price too, so that trading poses for moves is exercised
    lost = float(rng.choice([LOST_POSE_S, 0.7]))
    switch_s = float(rng.choice([0.0, 1.5]))
    got = assign_runs(share, lengths, stroke, change, switch_s, lost)
    assert got.shape == (r_n,) and got.dtype == np.int64
    best = min(
        _cost(a, share, lengths, stroke, change, switch_s, lost)
        for a in itertools.product(range(k_n), repeat=r_n)
    )
    assert _cost(got, share, lengths, stroke, change, switch_s, lost) == pytest.approx(best)


def test_the_default_change_price_counts_hand_overs() -> None:
    share = np.array([[1.0, 1.0, 0.0, 1.0], [0.0, 1.0, 1.0, 1.0]])
    got = assign_runs(share, np.full(4, 3.0), np.zeros(4))
    assert got.tolist() == [0, 0, 1, 1]  # one hand-over, where it must be
    assert assign_runs(np.zeros((3, 0)), np.zeros(0), np.zeros(0)).tolist() == []


def test_change_seconds_is_the_longer_of_the_turn_the_short_way_and_the_hoist() -> None:
    c = change_seconds([(0.0, 0.0), (270.0, 0.0), (90.0, 500.0)], 60.0, 250.0)
    assert c[0, 1] == pytest.approx(1.5)  # 270° is 90° the other way round
    assert c[0, 2] == pytest.approx(2.0)  # 90° = 1.5 s, 500 mm = 2.0 s
    assert c[1, 2] == pytest.approx(3.0)  # half a turn
    assert np.allclose(c, c.T) and np.all(np.diag(c) == 0)


def test_a_serpentine_one_station_runs_whole_stays_on_it() -> None:
    """A serpentine on one face, cut into passes and the short turns between them, over three
    strokes. State 0 runs every run whole; state 1 runs the turns whole and the passes all
    but a pose; state 2 runs the first stroke's runs whole, and a per-run argmax (the lowest
    index of the best) would already hand the turns over. All of it stays on state 0, across
    the strokes' ends too."""
    passes, turns = 6, 5
    runs_per_stroke = passes + turns
    lengths = np.tile([20.0 if j % 2 == 0 else 3.0 for j in range(runs_per_stroke)], 3)
    stroke = np.repeat(np.arange(3), runs_per_stroke)
    r_n = len(lengths)
    share = np.zeros((3, r_n))
    share[0] = 1.0
    share[1] = np.where(lengths > 3.0, 1.0 - 1.0 / lengths, 1.0)
    share[2, stroke == 0] = 1.0
    change = change_seconds([(0.0, 0.0), (90.0, 0.0), (0.0, 300.0)])
    got = assign_runs(share, lengths, stroke, change, 1.5)
    assert got.tolist() == [0] * r_n
    # the same from the state the first stroke's runs start on: 2 runs the whole first stroke,
    # so it may keep it, but it hands over once at most, at a stroke's end
    share[0, 0] = 0.9
    got = assign_runs(share, lengths, stroke, change, 1.5)
    assert got[0] == 2 and np.count_nonzero(np.diff(got)) == 1
    assert set(got[stroke > 0].tolist()) == {0}
