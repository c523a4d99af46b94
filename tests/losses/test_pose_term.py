"""The optional pose-wise Chamfer term of ``paintnet_loss`` (``pose_weight``, the cpu preset)."""

from __future__ import annotations

import pytest
import torch

from paintnet.losses import paintnet_loss, pose_chamfer


def _case():
    g = torch.Generator().manual_seed(0)
    pred = torch.randn(3, 7, 4, 6, generator=g, requires_grad=True)
    gt = torch.randn(3, 5, 4, 6, generator=g)
    poses = torch.randn(3, 20, 6, generator=g)
    return pred, gt, torch.tensor([5, 3, 4]), poses, torch.tensor([20, 11, 16])


def test_pose_term_adds_the_weighted_pose_chamfer():
    pred, gt, n_seg, poses, n_poses = _case()
    base, terms0 = paintnet_loss(pred, gt, n_seg)
    total, terms = paintnet_loss(
        pred, gt, n_seg, pose_weight=2.5, gt_poses=poses, gt_num_poses=n_poses
    )
    # slow version: per sample, plain cdist over the valid GT poses only
    slow = 0.0
    for b in range(3):
        d = torch.cdist(pred[b].reshape(-1, 6), poses[b, : n_poses[b]]) ** 2
        slow += d.min(1).values.mean() + d.min(0).values.mean()
    slow = slow / 3
    assert torch.allclose(terms["pose"], slow, atol=1e-5)
    assert torch.allclose(total, base + 2.5 * slow, atol=1e-5)
    assert torch.allclose(
        terms["pose"], pose_chamfer(pred.flatten(1, 2), poses, n_poses), atol=1e-6
    )
    assert "pose" not in terms0 and torch.equal(terms0["y2s"], terms["y2s"])
    (g_pose,) = torch.autograd.grad(total - base, pred)
    assert g_pose.abs().sum() > 0


def test_pose_term_needs_the_gt_poses():
    pred, gt, n_seg, _, _ = _case()
    with pytest.raises(ValueError):
        paintnet_loss(pred, gt, n_seg, pose_weight=1.0)
