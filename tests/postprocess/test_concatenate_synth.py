"""Concatenation on the synthetic PaintNet categories (paintnet.synth expert programs).

Expert programs are dense (a pose every 4 ms), so they are resampled time-uniformly to the
paper's per-category pose count before cutting into λ=4 / overlap-1 segments, as the dataset
does; τ is in the per-dataset normalised space. The paper's rule links any segment end to any
free segment start below τ — including the start of *another* expert stroke that begins where
one ends, which synthetic programs (like real ones) often do. So the checks are: every in-stroke
link is found on cuboids (whose strokes are separated by at least τ-ish costs) and each joined
stroke there is whole expert strokes in order; on every category the result is a partition of
the segments with only sub-τ links and most in-stroke links recovered.
"""

from __future__ import annotations

import numpy as np
import pytest

from paintnet import synth
from paintnet.conventions import PAPER_SCALE_FACTORS_MM
from paintnet.data.preprocess import resample_time_uniform
from paintnet.data.segments import make_segments
from paintnet.geometry.normalize import make_normalization
from paintnet.postprocess.concatenate import join_segment_chains, link_costs, link_features
from tests.postprocess.synthetic_strokes import covered_strokes

TRAJ_POINTS = {"cuboids": 2000, "windows": 500, "shelves": 4000, "containers": 1000}
SCALE = {
    "cuboids": PAPER_SCALE_FACTORS_MM["cuboids-v1"],
    "windows": PAPER_SCALE_FACTORS_MM["windows-v1"],
    "shelves": PAPER_SCALE_FACTORS_MM["shelves-v1"],
    "containers": PAPER_SCALE_FACTORS_MM["containers-v2"],
}


def _segments(category: str, index: int):
    mesh, prog, _ = synth.generate_sample(category, 0, index)
    norm = make_normalization(np.asarray(mesh.vertices), "per-dataset", SCALE[category])
    poses, idx = resample_time_uniform(prog.poses, prog.stroke_index, TRAJ_POINTS[category])
    return make_segments(norm.poses_to_model(poses), idx, 4, 1)


def _chains(segset, seed: int) -> list[np.ndarray]:
    perm = np.random.default_rng(seed).permutation(segset.num_segments)
    return [perm[c] for c in join_segment_chains(segset.segments[perm])]


@pytest.mark.parametrize("category", sorted(TRAJ_POINTS))
def test_partition_sub_tau_links_and_in_stroke_recall(category):
    ss = _segments(category, 0)
    chains = _chains(ss, 1)
    flat = np.concatenate(chains)
    assert sorted(flat.tolist()) == list(range(ss.num_segments))
    end, start = link_features(ss.segments)
    pairs = np.array([(c[i], c[i + 1]) for c in chains for i in range(len(c) - 1)])
    assert np.all(link_costs(end[pairs[:, 0]], start[pairs[:, 1]]) < 0.15)
    same = ss.stroke_index[:-1] == ss.stroke_index[1:]
    true_links = {(i, i + 1) for i in np.flatnonzero(same)}
    found = {tuple(map(int, p)) for p in pairs}
    assert len(true_links & found) / len(true_links) > 0.9


@pytest.mark.parametrize("index", [0, 1, 2, 3])
def test_cuboids_every_joined_stroke_is_whole_expert_strokes_in_order(index):
    ss = _segments("cuboids", index)
    original = covered_strokes(ss.segments, ss.stroke_index)
    first_seg = np.concatenate([[0], np.flatnonzero(np.diff(ss.stroke_index)) + 1])
    last_seg = np.concatenate([first_seg[1:] - 1, [ss.num_segments - 1]])
    chains = _chains(ss, index)
    covered = 0
    for c in chains:
        # Break the chain where it jumps from one expert stroke's last segment to another's first.
        cuts = [
            i + 1
            for i in range(len(c) - 1)
            if c[i + 1] != c[i] + 1 or ss.stroke_index[c[i + 1]] != ss.stroke_index[c[i]]
        ]
        for part in np.split(c, cuts):
            s = int(np.flatnonzero(first_seg == part[0])[0])  # starts at an expert stroke's start
            assert part[-1] == last_seg[s] and np.array_equal(
                part, np.arange(part[0], part[-1] + 1)
            )
            covered += 1
    assert covered == len(original)
