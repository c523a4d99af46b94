"""Joining by path masks: exact masks rebuild the expert's strokes, in order, on synthetic cuboids."""

from __future__ import annotations

import numpy as np
import pytest

from paintnet import synth
from paintnet.conventions import PAPER_SCALE_FACTORS_MM
from paintnet.data.preprocess import resample_time_uniform
from paintnet.data.segments import make_segments
from paintnet.geometry.normalize import make_normalization
from paintnet.postprocess.masks import assign_paths, join_by_masks, merge_path, order_path
from tests.postprocess.synthetic_strokes import covered_strokes


def _cuboid_segments(index: int):
    mesh, prog, _ = synth.generate_sample("cuboids", 0, index)
    norm = make_normalization(
        np.asarray(mesh.vertices), "per-dataset", PAPER_SCALE_FACTORS_MM["cuboids-v1"]
    )
    poses, idx = resample_time_uniform(prog.poses, prog.stroke_index, 1000)
    return make_segments(norm.poses_to_model(poses), idx, 4, 1)


def _exact_masks(seg_stroke: np.ndarray, q: int, rng: np.random.Generator):
    """Logits that put each stroke on its own random query (plus noise) and confidences that
    accept those queries and one extra query that no segment picks."""
    strokes = np.unique(seg_stroke)
    query = rng.permutation(q)[: len(strokes) + 1]
    logits = rng.normal(0.0, 1.0, (len(seg_stroke), q)) - 5.0
    logits[np.arange(len(seg_stroke)), query[np.searchsorted(strokes, seg_stroke)]] += 10.0
    conf = np.full(q, -3.0)
    conf[query] = 3.0  # query[-1] is confident but gets no segment: it is no stroke
    return logits, conf, query


@pytest.mark.parametrize("index", [0, 1])
def test_exact_masks_rebuild_the_expert_strokes(index):
    ss = _cuboid_segments(index)
    rng = np.random.default_rng(index)
    perm = rng.permutation(ss.num_segments)
    segs, stroke = ss.segments[perm], ss.stroke_index[perm]
    logits, conf, query = _exact_masks(stroke, 10, rng)
    strokes = join_by_masks(segs, logits, conf, overlap=1)
    expert = covered_strokes(ss.segments, ss.stroke_index)
    assert len(strokes) == len(expert) == 6
    # strokes come out in query order
    order = np.argsort(query[:-1])
    for got, want in zip(strokes, [expert[i] for i in order]):
        np.testing.assert_allclose(got, want, atol=1e-9)


def test_paths_need_confidence_and_fall_back_to_the_best_query():
    logits = np.array([[5.0, 0.0, 1.0], [0.0, 5.0, 1.0], [0.0, 0.0, 1.0]])
    assert assign_paths(logits, np.array([2.0, 2.0, 2.0])).tolist() == [0, 1, 2]
    assert assign_paths(logits, np.array([2.0, -2.0, 2.0])).tolist() == [0, 1, 1]
    assert assign_paths(logits, np.array([-5.0, -1.0, -3.0])).tolist() == [0, 0, 0]


def test_a_path_is_one_chain_and_jumps_are_not_averaged():
    rng = np.random.default_rng(3)
    segs = rng.normal(size=(9, 1, 6)) + 0.01 * np.arange(4)[None, :, None]  # short, far apart
    chain = order_path(segs)
    assert sorted(chain.tolist()) == list(range(9))
    merged = merge_path(segs, chain, overlap=1)  # random segments: every link is a jump
    np.testing.assert_allclose(merged, segs[chain].reshape(-1, 6))
    segs[chain[4], 0] = segs[chain[3], -1] + 1e-3  # these two share a pose
    merged = merge_path(segs, chain, overlap=1)
    assert len(merged) == 9 * 4 - 1
