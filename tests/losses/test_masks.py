"""Path-mask loss: equals a slow loop over every assignment; invariant to query and id order."""

from __future__ import annotations

import itertools
import math

import pytest
import torch

from paintnet.losses.masks import paintnet_mask_loss, path_mask_loss


def _bce(x: torch.Tensor, y: float) -> torch.Tensor:
    p = torch.sigmoid(x)
    return -(y * torch.log(p) + (1 - y) * torch.log(1 - p))


def slow_path_mask_loss(logits, conf, pred, gt, gt_lengths, gt_stroke, wm=1.0, wc=1.0):
    """Nearest GT by brute force, then the loss of *every* injective stroke → query map; min."""
    b, k, q = logits.shape
    per_sample = []
    for i in range(b):
        n = int(gt_lengths[i])
        if n == 0:
            continue
        ids = []
        for a in range(k):
            d = [float(((pred[i, a] - gt[i, j]) ** 2).sum()) for j in range(n)]
            ids.append(int(gt_stroke[i, d.index(min(d))]))
        strokes = sorted(set(ids))
        label = [strokes.index(s) for s in ids]
        candidates = []
        for sigma in itertools.permutations(range(q), len(strokes)):
            mask = sum(
                _bce(logits[i, a, c], 1.0 if c == sigma[label[a]] else 0.0)
                for a in range(k)
                for c in range(q)
            )
            cf = sum(_bce(conf[i, c], 1.0 if c in sigma else 0.0) for c in range(q))
            candidates.append(wm * mask / k + wc * cf / q)
        per_sample.append(min(candidates, key=lambda t: float(t.detach())))
    return sum(per_sample) / max(1, len(per_sample))


def _batch(seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    b, k, q, s, lam = 3, 7, 4, 6, 4
    gt = torch.randn(b, s, lam, 6, generator=g)
    lengths = torch.tensor([6, 0, 4])  # ragged, one sample without GT
    stroke = torch.tensor([[0, 0, 2, 2, 5, 5], [0] * 6, [3, 3, 1, 0, 0, 0]])
    # predictions near GT segments, so that every target stroke is hit
    pick = torch.randint(0, 4, (b, k), generator=g)
    pred = torch.gather(gt, 1, pick[..., None, None].expand(-1, -1, lam, 6))
    pred = pred + 0.05 * torch.randn(pred.shape, generator=g)
    logits = (2 * torch.randn(b, k, q, generator=g)).requires_grad_()
    conf = torch.randn(b, q, generator=g).requires_grad_()
    return logits, conf, pred, gt, lengths, stroke


@pytest.mark.parametrize("weights", [(1.0, 1.0), (0.3, 5.0)])
def test_mask_loss_equals_slow_loop_values_and_gradients(weights):
    logits, conf, pred, gt, lengths, stroke = _batch()
    fast, parts = path_mask_loss(logits, conf, pred, gt, lengths, stroke, *weights)
    g_fast = torch.autograd.grad(fast, [logits, conf])
    slow = slow_path_mask_loss(logits, conf, pred, gt, lengths, stroke, *weights)
    g_slow = torch.autograd.grad(slow, [logits, conf])
    assert math.isclose(float(fast.detach()), float(slow.detach()), rel_tol=1e-5)
    for a, b in zip(g_fast, g_slow):
        torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-6)
    assert parts["num_targets"].tolist()[1] == 0
    assert g_fast[0][1].abs().max() == 0  # the sample without GT gives no gradient


def test_loss_is_invariant_to_query_order_and_stroke_ids():
    logits, conf, pred, gt, lengths, stroke = _batch(1)
    base, parts = path_mask_loss(logits, conf, pred, gt, lengths, stroke)
    perm = torch.tensor([2, 0, 3, 1])
    permuted, p_parts = path_mask_loss(logits[..., perm], conf[:, perm], pred, gt, lengths, stroke)
    assert math.isclose(float(base.detach()), float(permuted.detach()), rel_tol=1e-6)
    # the same strokes get the same (renamed) queries: perm maps new query -> old query
    a, pa = parts["assignment"], p_parts["assignment"]
    ok = a >= 0
    assert torch.equal(perm[pa[ok]], a[ok])
    renamed = torch.tensor([9, 4, 7, 1, 0, 3])[stroke]  # any injective renaming of stroke ids
    relabelled, _ = path_mask_loss(logits, conf, pred, gt, lengths, renamed)
    assert math.isclose(float(base.detach()), float(relabelled.detach()), rel_tol=1e-6)


def test_full_masks_loss_adds_the_segment_terms():
    logits, conf, pred, gt, lengths, stroke = _batch(2)
    pred = pred.clone().requires_grad_()
    total, terms = paintnet_mask_loss(pred, logits, conf, gt, lengths, stroke, alpha=0.5)
    assert {"y2s", "b2e", "mask", "conf"} <= set(terms)
    expected = terms["y2s"] + 0.5 * terms["b2e"] + terms["mask"] + terms["conf"]
    assert math.isclose(float(total.detach()), float(expected), rel_tol=1e-5)
    # the mask terms do not move the segments: their gradient is the segment loss's alone
    g_total = torch.autograd.grad(total, pred, retain_graph=True)[0]
    from paintnet.losses import paintnet_loss

    seg, _ = paintnet_loss(pred, gt, lengths, alpha=0.5)
    torch.testing.assert_close(g_total, torch.autograd.grad(seg, pred)[0])
