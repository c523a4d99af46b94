"""Losses against loop-by-loop implementations of the paper's equations (values and gradients)."""

import pytest
import torch

from paintnet.losses import attraction_loss, paintnet_loss, pose_chamfer, segment_chamfer
from paintnet.losses.chamfer import nearest_index, nearest_sq_dist
from paintnet.losses.paintnet import begin_end_features


def _sq(a, b):
    return ((a - b) ** 2).sum()


def loop_y2s(pred, gt, lengths):
    """Eq. (1) per sample, batch mean, one pair at a time."""
    out = []
    for b in range(pred.shape[0]):
        ys = [pred[b, k].flatten() for k in range(pred.shape[1])]
        ss = [gt[b, s].flatten() for s in range(int(lengths[b]))]
        t1 = sum(min(_sq(y, s) for s in ss) for y in ys) / len(ys)
        t2 = sum(min(_sq(s, y) for y in ys) for s in ss) / len(ss)
        out.append(t1 + t2)
    return torch.stack(out).mean()


def loop_b2e(pred, legacy=False):
    """Eq. (2) with j != k and 1/(2K*), batch mean."""
    out = []
    for b in range(pred.shape[0]):
        k_star = pred.shape[1]
        feats_b, feats_e = [], []
        for k in range(k_star):
            seg = pred[b, k]
            v0 = seg[1, :3] - seg[0, :3]
            v1 = v0 if legacy else seg[-1, :3] - seg[-2, :3]
            feats_b.append(torch.cat([seg[0], v0]))
            feats_e.append(torch.cat([seg[-1], v1]))
        total = 0
        for k in range(k_star):
            total = total + min(_sq(feats_b[k], feats_e[j]) for j in range(k_star) if j != k)
            total = total + min(_sq(feats_e[k], feats_b[j]) for j in range(k_star) if j != k)
        out.append(total / (2 * k_star))
    return torch.stack(out).mean()


def loop_pose(pred, gt, lengths):
    out = []
    for b in range(pred.shape[0]):
        ps, gs = pred[b], gt[b, : int(lengths[b])]
        t1 = sum(min(_sq(p, g) for g in gs) for p in ps) / len(ps)
        t2 = sum(min(_sq(g, p) for p in ps) for g in gs) / len(gs)
        out.append(t1 + t2)
    return torch.stack(out).mean()


def _inputs(seed, lam=4, k=9, s_max=7):
    g = torch.Generator().manual_seed(seed)
    pred = torch.randn(3, k, lam, 6, generator=g, dtype=torch.float64, requires_grad=True)
    gt = torch.randn(3, s_max, lam, 6, generator=g, dtype=torch.float64)
    lengths = torch.tensor([s_max, 3, 1])
    gt[1, 3:] = 1e3  # padding must not matter, whatever its value
    gt[2, 1:] = -7.0
    return pred, gt, lengths


def _grad(f, x):
    (g,) = torch.autograd.grad(f, x)
    return g


@pytest.mark.parametrize("seed", [0, 1])
def test_segment_chamfer_matches_loop(seed):
    pred, gt, lengths = _inputs(seed)
    fast, slow = segment_chamfer(pred, gt, lengths), loop_y2s(pred, gt, lengths)
    torch.testing.assert_close(fast, slow)
    torch.testing.assert_close(_grad(fast, pred), _grad(slow, pred))


@pytest.mark.parametrize("legacy", [False, True])
def test_attraction_matches_loop(legacy):
    pred, _, _ = _inputs(3, lam=5, k=8)
    fast, slow = attraction_loss(pred, legacy), loop_b2e(pred, legacy)
    torch.testing.assert_close(fast, slow)
    torch.testing.assert_close(_grad(fast, pred), _grad(slow, pred))
    assert not torch.allclose(attraction_loss(pred, not legacy), fast)


def test_attraction_excludes_same_segment():
    """A segment whose own end sits on its own begin gets no credit for it (j != k)."""
    seg = torch.zeros(1, 2, 2, 6, dtype=torch.float64)
    seg[0, 0, :, 0] = torch.tensor([0.0, 0.0])  # begin == end of segment 0 (zero velocity)
    seg[0, 1, :, 0] = torch.tensor([3.0, 3.0])
    begin, end = begin_end_features(seg)
    assert torch.equal(begin[0, 0], end[0, 0])
    # nearest other: |0 - 3|^2 = 9 for each of the 4 terms, / (2 K*) = 4 -> 36 / 4
    torch.testing.assert_close(attraction_loss(seg), torch.tensor(9.0, dtype=torch.float64))


def test_total_loss_and_point_wise():
    pred, gt, lengths = _inputs(4)
    total, terms = paintnet_loss(pred, gt, lengths, alpha=0.5)
    torch.testing.assert_close(total, terms["y2s"] + 0.5 * terms["b2e"])
    scaled, _ = paintnet_loss(pred, gt, lengths, alpha=0.5, scale=100.0)
    torch.testing.assert_close(scaled, 100 * total)
    p1, g1, l1 = _inputs(5, lam=1)
    total1, terms1 = paintnet_loss(p1, g1, l1)
    assert terms1["b2e"] == 0
    torch.testing.assert_close(total1, loop_y2s(p1, g1, l1))


def test_pose_chamfer_matches_loop_with_ragged_gt():
    pred, gt, lengths = _inputs(6)
    pp, gp = pred.flatten(1, 2), gt.flatten(1, 2)
    fast, slow = pose_chamfer(pp, gp, lengths * 4), loop_pose(pp, gp, lengths * 4)
    torch.testing.assert_close(fast, slow)
    torch.testing.assert_close(_grad(fast, pred), _grad(slow, pred))


def test_reductions_and_empty_gt():
    pred, gt, lengths = _inputs(7)
    lengths = torch.tensor([7, 0, 2])
    per = segment_chamfer(pred, gt, lengths, reduction="none")
    assert per.shape == (3,) and per[1] == 0
    torch.testing.assert_close(segment_chamfer(pred, gt, lengths), per.sum() / 2)
    torch.testing.assert_close(segment_chamfer(pred, gt, lengths, reduction="sum"), per.sum())


def test_chunked_nearest_index_and_gradcheck():
    g = torch.Generator().manual_seed(8)
    x = torch.randn(2, 37, 5, generator=g, dtype=torch.float64)
    y = torch.randn(2, 23, 5, generator=g, dtype=torch.float64)
    valid = torch.arange(23)[None] < torch.tensor([[23], [11]])
    full = torch.cdist(x, y).masked_fill(~valid[:, None], float("inf")).argmin(-1)
    assert torch.equal(nearest_index(x, y, valid, chunk_elems=50), full)
    diag = nearest_index(x[:, :23], y, None, exclude_diagonal=True, chunk_elems=40)
    assert not (diag == torch.arange(23)).any()
    xg = x[:, :9, :4].clone().requires_grad_(True)
    yg = y[:, :7, :4].clone().requires_grad_(True)
    assert torch.autograd.gradcheck(
        lambda a, b: nearest_sq_dist(a, b, torch.tensor([7, 4])), (xg, yg)
    )


def test_loss_under_bf16_autocast_stays_float32():
    pred, gt, lengths = _inputs(9)
    pred32, gt32 = pred.detach().float(), gt.float()
    with torch.autocast("cpu", dtype=torch.bfloat16):
        val = segment_chamfer(pred32, gt32, lengths)
    assert val.dtype == torch.float32
    torch.testing.assert_close(val, segment_chamfer(pred32, gt32, lengths))
