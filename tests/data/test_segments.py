import numpy as np
import pytest

from paintnet.data.segments import k_star, make_segments


def paper_k(stroke_lengths, lam):
    """Paper §IV-A: K = Σ_i ⌊(N_i − λ)/(λ − 1)⌋ + 1 (overlap 1), strokes ≥ λ."""
    return sum((n - lam) // (lam - 1) + 1 for n in stroke_lengths if n >= lam)


@pytest.mark.parametrize("seed", range(20))
def test_segment_count_matches_paper_formula(seed):
    rng = np.random.default_rng(seed)
    lam = int(rng.integers(2, 11))
    lengths = rng.integers(1, 60, size=int(rng.integers(1, 8)))
    sidx = np.repeat(np.arange(len(lengths)), lengths)
    poses = rng.normal(size=(len(sidx), 6))
    seg = make_segments(poses, sidx, lam, overlap=1)
    assert seg.num_segments == paper_k(lengths, lam)
    assert seg.segments.shape[1:] == (lam, 6)
    assert seg.dropped_strokes == tuple(int(i) for i in np.flatnonzero(lengths < lam))
    # The upper bound K* over the whole program holds.
    assert seg.num_segments <= k_star(len(sidx), lam, 1)


@pytest.mark.parametrize("overlap", [0, 1, 2, 3])
def test_segments_are_consecutive_poses_of_one_stroke(overlap, rng):
    lam = 4
    lengths = [10, 3, 17]
    sidx = np.repeat(np.arange(3), lengths)
    poses = np.arange(len(sidx) * 6, dtype=float).reshape(-1, 6)
    seg = make_segments(poses, sidx, lam, overlap)
    for s, k in zip(seg.segments, seg.stroke_index):
        rows = (s[:, 0] / 6).astype(int)
        assert np.all(np.diff(rows) == 1)
        assert np.all(sidx[rows] == k)
    # Neighbouring segments of a stroke share exactly `overlap` poses.
    for a, b, ka, kb in zip(
        seg.segments[:-1], seg.segments[1:], seg.stroke_index[:-1], seg.stroke_index[1:]
    ):
        if ka == kb:
            shared = len(set(a[:, 0]) & set(b[:, 0]))
            assert shared == overlap
    assert 1 in seg.dropped_strokes  # the 3-pose stroke, original index kept


def test_k_star_values():
    # Reference §2.6: traj points 2000/500/4000/1000 -> 666/166/1333/333 (λ 4, o 1).
    assert [k_star(n, 4, 1) for n in (2000, 500, 4000, 1000)] == [666, 166, 1333, 333]
    assert [k_star(n, 4, 0) for n in (2000, 500, 4000, 1000)] == [500, 125, 1000, 250]
    assert k_star(2000, 1, 0) == 2000
    with pytest.raises(ValueError):
        k_star(10, 4, 4)
