"""The path-mask planner: shapes, segments unchanged by the mask head, and an overfit that recovers
the expert's exact stroke count from one forward pass."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from paintnet.losses.masks import paintnet_mask_loss, segment_stroke_targets
from paintnet.model.build import ModelConfig, build_model, compute_groups
from paintnet.model.masks import PathMaskOutput
from paintnet.postprocess.masks import assign_paths, join_by_masks
from tests.model.test_overfit import _part


@pytest.fixture
def one_thread():
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def _cfg(**kw):
    values = {"kind": "masks", "num_segments": 50, "hidden": (128, 128), "dropout": 0.0, **kw}
    return ModelConfig(**values).with_encoder("tiny")


def test_forward_shapes_and_segments_equal_the_plain_call():
    cfg = _cfg(num_paths=5)
    model = build_model(cfg, seed=0).eval()
    pts = torch.rand(2, 256, 3) * 2 - 1
    groups = compute_groups(pts.numpy(), cfg)
    out = model(pts, groups=groups, with_masks=True)
    assert isinstance(out, PathMaskOutput)
    assert out.segments.shape == (2, 50, 4, 6)
    assert out.mask_logits.shape == (2, 50, 5) and out.conf_logits.shape == (2, 5)
    torch.testing.assert_close(model(pts, groups=groups), out.segments)
    assert ModelConfig.from_dict(cfg.to_dict()) == cfg


def test_tiny_model_overfits_two_parts_to_the_exact_stroke_count(one_thread):
    """Two parts with 3 raster strokes each: after training, the masks join exactly 3 strokes."""
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    parts = [_part(rng, 1.0), _part(rng, 0.5)]
    points = torch.from_numpy(np.stack([p[0] for p in parts]))
    segs = torch.from_numpy(np.stack([p[1] for p in parts]))
    n_seg = segs.shape[1]
    stroke = torch.from_numpy(np.repeat(np.arange(3), n_seg // 3))[None].expand(2, -1)
    seg_len = torch.tensor([n_seg] * 2)
    cfg = _cfg(num_paths=6)
    model = build_model(cfg, seed=0)
    groups = compute_groups(points.numpy(), cfg)
    opt = torch.optim.Adam(model.parameters(), lr=2e-3)
    for _ in range(100):
        out = model(points, groups=groups, with_masks=True)
        loss, _ = paintnet_mask_loss(
            out.segments, out.mask_logits, out.conf_logits, segs, seg_len, stroke, alpha=0.5
        )
        opt.zero_grad()
        loss.backward()
        opt.step()
    # Train-mode BatchNorm, as in test_overfit: the running statistics of 100 steps on a batch
    # of two are not this batch's, and in eval mode the segments then collapse onto one stroke
    # (measured: 45 of 50 segments in one path), so an eval-mode count of 3 was luck.
    with torch.no_grad():
        out = model(points, groups=groups, with_masks=True)
        target = segment_stroke_targets(out.segments, segs, seg_len, stroke).numpy()
    for b in range(2):
        labels = assign_paths(out.mask_logits[b].numpy(), out.conf_logits[b].numpy())
        # Every path holds the segments of exactly one expert stroke and vice versa.
        pairs = set(zip(labels.tolist(), target[b].tolist(), strict=True))
        assert len(pairs) == len(set(labels.tolist())) == len(set(target[b].tolist())) == 3
        strokes = join_by_masks(
            out.segments[b].numpy(), out.mask_logits[b].numpy(), out.conf_logits[b].numpy()
        )
        assert len(strokes) == 3
        assert sum(len(s) for s in strokes) >= 50 * 3  # every segment is in some stroke
