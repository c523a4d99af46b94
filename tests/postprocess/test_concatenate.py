"""Intra-stroke concatenation: fast vs slow, graph invariants, expert-stroke rebuild, merging."""

from __future__ import annotations

import numpy as np
import pytest

from paintnet.errors import InputError
from paintnet.geometry.normalize import Normalization
from paintnet.postprocess.concatenate import (
    chains_from_links,
    join_program,
    join_segment_chains,
    join_segments,
    link_costs,
    link_features,
    link_segments,
    link_segments_slow,
    merge_chain,
    segments_from_program,
)
from paintnet.program import Program
from tests.postprocess.synthetic_strokes import covered_strokes, expert_segments


def _random_segments(rng: np.random.Generator, n: int, lam: int = 4) -> np.ndarray:
    """Random walks with a drift, so that many ends lie near many starts."""
    base = rng.normal(size=(n, 1, 6)) * rng.uniform(0.05, 0.5)
    steps = rng.normal(size=(n, lam, 6)) * 0.03
    return base + np.cumsum(steps, axis=1)


@pytest.mark.parametrize("candidates", [1, 2, 16])
def test_fast_matches_slow(candidates):
    rng = np.random.default_rng(1)
    for _ in range(25):
        segs = _random_segments(rng, int(rng.integers(2, 90)))
        tau = float(rng.uniform(0.01, 1.0))
        fast = link_segments(segs, tau, candidates=candidates)
        slow = link_segments_slow(segs, tau)
        np.testing.assert_array_equal(fast, slow)


def test_graph_invariants_and_greedy_maximality():
    rng = np.random.default_rng(2)
    for _ in range(20):
        segs = _random_segments(rng, int(rng.integers(2, 120)))
        tau = float(rng.uniform(0.01, 0.5))
        nxt = link_segments(segs, tau)
        linked = nxt[nxt >= 0]
        assert len(np.unique(linked)) == len(linked)  # at most one incoming edge
        assert np.all(linked != np.flatnonzero(nxt >= 0))  # no self loops
        chains = chains_from_links(nxt)
        flat = np.concatenate(chains)
        assert sorted(flat.tolist()) == list(range(len(segs)))  # each segment in one chain
        end, start = link_features(segs)
        k = np.flatnonzero(nxt >= 0)
        assert np.all(link_costs(end[k], start[nxt[k]]) < tau)
        # Nothing admissible is left below tau: every chain tail to every other chain head.
        tails = [c[-1] for c in chains]
        heads = [c[0] for c in chains]
        for a, t in enumerate(tails):
            for b, h in enumerate(heads):
                if a != b:
                    assert link_costs(end[t], start[h]) >= tau


def test_rebuilds_shuffled_expert_strokes_over_many_seeds():
    for seed in range(12):
        segs, seg_stroke, norm = expert_segments(seed)
        original = covered_strokes(segs, seg_stroke)
        perm = np.random.default_rng(100 + seed).permutation(len(segs))
        strokes = join_segments(segs[perm], weight_orient=norm.weight_orient)
        assert len(strokes) == len(original), seed
        remaining = list(range(len(original)))
        for s in strokes:
            match = [i for i in remaining if len(original[i]) == len(s)]
            match = [i for i in match if np.abs(original[i] - s).max() < 1e-6]
            assert len(match) == 1, seed
            remaining.remove(match[0])


def test_rebuild_in_millimetres_through_join_program():
    segs, seg_stroke, norm = expert_segments(3)
    mm = norm.poses_from_model(segs)
    perm = np.random.default_rng(0).permutation(len(segs))
    program = Program.from_strokes(list(mm[perm]))
    joined = join_program(program, norm)
    original = [norm.poses_from_model(s) for s in covered_strokes(segs, seg_stroke)]
    assert joined.num_strokes == len(original)
    assert list(joined.stroke_ids) == list(range(joined.num_strokes))
    for s in joined.strokes():
        assert min(np.abs(o - s).max() if len(o) == len(s) else np.inf for o in original) < 1e-6


def test_closed_loop_is_not_closed_into_a_cycle():
    th = np.linspace(0, 2 * np.pi, 3 * 20 + 1)  # 20 segments of 4 poses, first = last pose
    ring = np.stack([np.cos(th), np.sin(th), 0 * th, 0 * th, 0 * th + 0.25, 0 * th], axis=1) * [
        0.5,
        0.5,
        1,
        1,
        1,
        1,
    ]
    segs = np.stack([ring[3 * i : 3 * i + 4] for i in range(20)])
    chains = join_segment_chains(segs[::-1].copy())
    assert len(chains) == 1 and len(chains[0]) == 20


def test_touching_strokes_are_chained_by_the_papers_rule():
    """The rule links any end/start pair below tau, even across expert strokes."""
    x = np.linspace(0, 0.3, 7)
    a = np.stack([x, 0 * x, 0 * x, 0 * x, 0 * x, 0.25 + 0 * x], axis=1)
    b = a + [0.31, 0.0, 0, 0, 0, 0]  # starts 0.01 after a ends, same heading
    segs = np.stack([a[:4], a[3:], b[:4], b[3:]])
    assert [c.tolist() for c in join_segment_chains(segs)] == [[0, 1, 2, 3]]
    assert len(join_segment_chains(segs, tau=1e-5)) == 2


def test_merge_averages_overlap_and_renormalises_direction():
    s1 = np.array([[0, 0, 0, 0.25, 0, 0], [1, 0, 0, 0.25, 0, 0]], float)
    s2 = np.array([[1, 1, 0, 0, 0.25, 0], [2, 1, 0, 0, 0.25, 0]], float)
    out = merge_chain(np.stack([s1, s2]), np.array([0, 1]), overlap=1, weight_orient=0.25)
    assert out.shape == (3, 6)
    np.testing.assert_allclose(out[1, :3], [1, 0.5, 0])
    np.testing.assert_allclose(np.linalg.norm(out[1, 3:]), 0.25)
    np.testing.assert_allclose(out[1, 3:], [0.25 / np.sqrt(2), 0.25 / np.sqrt(2), 0])
    np.testing.assert_array_equal(out[0], s1[0])
    np.testing.assert_array_equal(out[2], s2[1])
    no_overlap = merge_chain(np.stack([s1, s2]), np.array([0, 1]), overlap=0)
    assert no_overlap.shape == (4, 6)


def test_every_segment_lands_in_one_stroke_even_unjoined():
    rng = np.random.default_rng(5)
    segs = rng.normal(size=(30, 4, 6)) * 3.0  # far apart: nothing joins
    strokes = join_segments(segs)
    assert len(strokes) == 30
    assert sum(len(s) for s in strokes) == 30 * 4


def test_segments_from_program_validates():
    prog = Program.from_strokes([np.zeros((4, 6)) + [0, 0, 0, 1, 0, 0], np.ones((3, 6))])
    with pytest.raises(InputError, match="pred.txt.*stroke 1 has 3 poses"):
        segments_from_program(prog, "pred.txt")
    single = Program.from_strokes([np.zeros((1, 6)) + [0, 0, 0, 1, 0, 0]] * 2)
    with pytest.raises(InputError, match="at least 2 poses"):
        segments_from_program(single, "p.txt")
    good = Program.from_strokes([np.zeros((4, 6)) + [0, 0, 0, 1, 0, 0]] * 3)
    assert segments_from_program(good).shape == (3, 4, 6)


def test_tau_is_measured_in_the_given_normalisation():
    x = np.linspace(0, 300, 7)  # mm; the gap between the halves is 60 mm
    a = np.stack([x, 0 * x, 0 * x, 0 * x, 0 * x, 1 + 0 * x], axis=1)
    segs = [a[:4], a[3:] + [60, 0, 0, 0, 0, 0]]
    prog = Program.from_strokes(segs)
    assert join_program(prog, Normalization((0.0, 0.0, 0.0), 1000.0)).num_strokes == 1
    assert join_program(prog, Normalization((0.0, 0.0, 0.0), 100.0)).num_strokes == 2
