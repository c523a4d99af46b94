"""Multi-path baseline: stroke resampling to a fixed shape and its Chamfer loss."""

import numpy as np
import torch

from paintnet.losses import multipath_loss, segment_chamfer, strokes_to_fixed
from paintnet.losses.multipath import resample_to_count, strokes_to_fixed_batch


def _stroke(n, x0, w=0.25):
    t = np.linspace(0, 1, n)
    d = np.stack([np.zeros(n), np.sin(t), -np.cos(t)], 1) * w
    return np.concatenate([np.stack([x0 + t * 2, t**2, np.zeros(n)], 1), d], 1)


def test_resample_equal_arc_length_keeps_ends_and_direction_length():
    s = _stroke(17, 0.0)
    r = resample_to_count(s, 40)
    np.testing.assert_allclose(r[[0, -1]], s[[0, -1]], atol=1e-12)
    steps = np.linalg.norm(np.diff(r[:, :3], axis=0), axis=1)
    assert steps.std() / steps.mean() < 0.05  # equal spacing on the polyline (up to chords)
    np.testing.assert_allclose(np.linalg.norm(r[:, 3:], axis=1), 0.25, rtol=1e-9)
    assert np.allclose(resample_to_count(s[:1], 5), s[:1])


def test_strokes_to_fixed_pads_and_keeps_longest():
    strokes = [_stroke(10, 0.0), _stroke(3, 5.0)[:, :] * [1, 1, 1, 1, 1, 1], _stroke(30, 9.0)]
    strokes[1][:, :3] *= 0.1  # shortest path
    poses = np.concatenate(strokes)
    idx = np.repeat([0, 1, 2], [10, 3, 30])
    out, n = strokes_to_fixed(poses, idx, 4, 8)
    assert out.shape == (4, 8, 6) and n == 3 and not out[3].any()
    out2, n2 = strokes_to_fixed(poses, idx, 2, 8)
    assert n2 == 2
    np.testing.assert_allclose(out2[0], resample_to_count(strokes[0], 8), atol=1e-6)
    np.testing.assert_allclose(out2[1], resample_to_count(strokes[2], 8), atol=1e-6)
    batch, counts = strokes_to_fixed_batch([(poses, idx), (poses[:10], idx[:10])], 3, 8)
    assert batch.shape == (2, 3, 8, 6) and counts.tolist() == [3, 1]


def test_multipath_loss_is_stroke_chamfer():
    g = torch.Generator().manual_seed(0)
    pred = torch.randn(2, 5, 8, 6, generator=g)
    gt = torch.randn(2, 4, 8, 6, generator=g)
    lengths = torch.tensor([4, 2])
    torch.testing.assert_close(
        multipath_loss(pred, gt, lengths), segment_chamfer(pred, gt, lengths)
    )
    assert multipath_loss(gt[:, :4], gt, torch.tensor([4, 4])) == 0
