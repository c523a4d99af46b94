"""A tiny planner overfits two synthetic parts: PCD falls by 10x within a few hundred CPU steps."""

import numpy as np
import pytest
import torch

from paintnet.data.segments import make_segments
from paintnet.losses import paintnet_loss, pose_chamfer
from paintnet.model.build import ModelConfig, build_model, compute_groups


def _part(rng, height):
    """Box surface cloud (512 points) and a 3-pass raster on its -y face, in normalised space."""
    pts = rng.uniform(-1, 1, (512, 3))
    axis = rng.integers(0, 3, 512)
    pts[np.arange(512), axis] = np.sign(pts[np.arange(512), axis])
    pts[:, 2] *= height
    strokes = []
    for i, z in enumerate(np.linspace(-0.6 * height, 0.6 * height, 3)):
        t = np.linspace(-0.8, 0.8, 68) * (1 if i % 2 == 0 else -1)
        pos = np.stack([t, np.full_like(t, -1.0), np.full_like(t, z)], 1)
        strokes.append(np.concatenate([pos, np.tile([0.0, 0.25, 0.0], (68, 1))], 1))
    poses = np.concatenate(strokes)
    segs = make_segments(poses, np.repeat(np.arange(3), 68), 4, 1).segments
    return pts.astype(np.float32), segs.astype(np.float32), poses.astype(np.float32)


@pytest.fixture
def one_thread():
    """Many tiny ops: one thread is faster and robust to a loaded machine (no spin barriers)."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def test_tiny_model_overfits_two_parts(one_thread):
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    parts = [_part(rng, 1.0), _part(rng, 0.5)]
    points = torch.from_numpy(np.stack([p[0] for p in parts]))
    segs = torch.from_numpy(np.stack([p[1] for p in parts]))
    poses = torch.from_numpy(np.stack([p[2] for p in parts]))
    seg_len = torch.tensor([segs.shape[1]] * 2)
    pose_len = torch.tensor([poses.shape[1]] * 2)
    cfg = ModelConfig(num_segments=50, hidden=(128, 128), dropout=0.0).with_encoder("tiny")
    model = build_model(cfg, seed=0)
    groups = compute_groups(points.numpy(), cfg)
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)

    def pcd():  # train-mode BN (batch statistics of this batch of 2), no dropout
        with torch.no_grad():
            pred = model(points, groups=groups).flatten(1, 2)
            return 1e4 * pose_chamfer(pred, poses, pose_len, reduction="none")

    before = pcd()
    for _ in range(120):
        loss, _ = paintnet_loss(model(points, groups=groups), segs, seg_len, alpha=0.5)
        opt.zero_grad()
        loss.backward()
        opt.step()
    after = pcd()
    assert (after < before / 10).all(), (before, after)
