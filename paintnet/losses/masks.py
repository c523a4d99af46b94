"""Path-mask loss: which predicted segment belongs to which expert stroke (MaskPlanner's idea).

Targets. Every predicted segment takes the stroke of its nearest GT segment (the forward Chamfer
match of L_y2s, 6λ-D squared Euclidean). A sample's target paths are the strokes that received at
least one predicted segment (an expert stroke no prediction lands on cannot be asked for).

Loss per sample, with mask logits ``l`` ``(K, Q)``, confidence logits ``c`` ``(Q,)``, an injective
assignment σ of target strokes to queries, ``Y[k, q] = 1`` iff ``q = σ(stroke(k))`` and
``z[q] = 1`` iff q is assigned::

    L_mask = (1/K) Σ_k Σ_q BCE(l[k, q], Y[k, q])       L_conf = (1/Q) Σ_q BCE(c[q], z[q])
    L = w_mask · L_mask + w_conf · L_conf

Every query is supervised: an unassigned query is pushed to an empty mask and low confidence, so
the number of confident, non-empty queries is the number of strokes.

Matching. Since ``BCE(x, 1) − BCE(x, 0) = −x``, the part of L that depends on σ is
``Σ_t C[σ(t), t]`` with ``C[q, t] = −(w_mask/K) Σ_{k ∈ t} l[k, q] − (w_conf/Q) c[q]``, so the
Hungarian assignment on C (scipy's ``linear_sum_assignment``) minimises L *exactly* over all
assignments — it is the soft overlap of query q's mask with stroke t, plus q's confidence.
MaskPlanner matches on the masks' BCE alone and supervises only matched masks; here matching and
loss are the same objective. With more target strokes than queries the Q best are matched and the
segments of the rest have all-zero targets (logged).

Reduction: mean over the samples that have GT segments.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from paintnet.losses.chamfer import length_mask, nearest_index

log = logging.getLogger(__name__)


@torch.no_grad()
def segment_stroke_targets(
    pred: torch.Tensor, gt: torch.Tensor, gt_lengths: torch.Tensor, gt_stroke: torch.Tensor
) -> torch.Tensor:
    """``(B, K)`` stroke id of the nearest valid GT segment of every predicted segment.

    ``pred`` ``(B, K, λ, 6)``, ``gt`` ``(B, S, λ, 6)`` padded, ``gt_stroke`` ``(B, S)`` padded.
    Samples without GT segments get 0 (callers skip them).
    """
    valid = length_mask(gt_lengths, gt.shape[1], gt.shape[0], gt.device)
    idx = nearest_index(pred.flatten(2), gt.flatten(2), valid)
    return torch.gather(gt_stroke.to(idx.device), 1, idx)


def relabel(targets: torch.Tensor, valid: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Per sample, stroke ids → ``0..T_b−1`` in ascending id order; returns ``(labels, T (B,))``.

    Invalid rows get label 0 (they are masked everywhere).
    """
    labels = torch.zeros_like(targets)
    counts = torch.zeros(targets.shape[0], dtype=torch.long, device=targets.device)
    for b in range(targets.shape[0]):
        ids = targets[b][valid[b]]
        if len(ids) == 0:
            continue
        uniq, inv = torch.unique(ids, return_inverse=True)
        labels[b, valid[b]] = inv
        counts[b] = len(uniq)
    return labels, counts


def match_paths(
    mask_logits: torch.Tensor,
    conf_logits: torch.Tensor,
    labels: torch.Tensor,
    counts: torch.Tensor,
    seg_valid: torch.Tensor,
    mask_weight: float = 1.0,
    conf_weight: float = 1.0,
) -> torch.Tensor:
    """``(B, T_max)`` query assigned to each target stroke (−1: not assigned), by Hungarian.

    Minimises the loss of the module docstring exactly (cost ``C[q, t]`` there).
    """
    from scipy.optimize import linear_sum_assignment

    b, _, q = mask_logits.shape
    t_max = max(1, int(counts.max())) if len(counts) else 1
    with torch.no_grad():
        onehot = F.one_hot(labels, t_max).to(mask_logits.dtype) * seg_valid[..., None]
        overlap = torch.einsum("bkq,bkt->bqt", mask_logits.detach().float(), onehot.float())
        n_seg = seg_valid.sum(1).clamp_min(1).to(overlap.dtype)
        cost = -(mask_weight / n_seg)[:, None, None] * overlap
        cost = cost - (conf_weight / q) * conf_logits.detach().float()[:, :, None]
        cost_np = cost.cpu().numpy().astype(np.float64)
    out = np.full((b, t_max), -1, dtype=np.int64)
    for i in range(b):
        t = int(counts[i])
        if t == 0:
            continue
        if t > q:
            log.warning("%d target strokes but only %d path queries; %d unmatched", t, q, t - q)
        rows, cols = linear_sum_assignment(cost_np[i, :, :t])
        out[i, cols] = rows
    return torch.from_numpy(out).to(mask_logits.device)


def path_mask_loss(
    mask_logits: torch.Tensor,
    conf_logits: torch.Tensor,
    pred: torch.Tensor,
    gt: torch.Tensor,
    gt_lengths: torch.Tensor,
    gt_stroke: torch.Tensor,
    mask_weight: float = 1.0,
    conf_weight: float = 1.0,
    pred_lengths: torch.Tensor | None = None,
) -> tuple[torch.Tensor, dict[str, Any]]:
    """``w_mask · L_mask + w_conf · L_conf`` (batch mean) and its parts (module docstring).

    Args:
        mask_logits: ``(B, K, Q)``; conf_logits: ``(B, Q)``; pred: ``(B, K, λ, 6)`` segments (only
            used to find targets); gt, gt_lengths: padded GT segments; gt_stroke: ``(B, S)`` stroke
            id of each GT segment; pred_lengths: optional, for padded predictions.

    Returns ``(loss, {"mask", "conf" (detached), "assignment" (B, T_max), "num_targets" (B,)})``.
    """
    b, k, q = mask_logits.shape
    seg_valid = length_mask(pred_lengths, k, b, pred.device)
    has_gt = torch.as_tensor(gt_lengths, device=pred.device) > 0
    seg_valid = seg_valid & has_gt[:, None]
    targets = segment_stroke_targets(pred.float(), gt.float(), gt_lengths, gt_stroke)
    labels, counts = relabel(targets, seg_valid)
    assign = match_paths(
        mask_logits, conf_logits, labels, counts, seg_valid, mask_weight, conf_weight
    )
    # Y[b, k, q] = 1 iff q is the query assigned to segment k's stroke.
    seg_query = torch.gather(assign, 1, labels)  # (B, K), −1 where the stroke is unassigned
    y = F.one_hot(seg_query.clamp_min(0), q).to(mask_logits.dtype)
    y = y * ((seg_query >= 0) & seg_valid)[..., None]
    bce = F.binary_cross_entropy_with_logits(mask_logits.float(), y.float(), reduction="none")
    n_seg = seg_valid.sum(1).clamp_min(1).float()
    mask_per = (bce.sum(-1) * seg_valid).sum(1) / n_seg
    z = torch.zeros(b, q, device=mask_logits.device)
    rows = torch.arange(b, device=assign.device)[:, None].expand_as(assign)
    ok = assign >= 0
    z[rows[ok], assign[ok]] = 1.0
    conf_per = F.binary_cross_entropy_with_logits(conf_logits.float(), z, reduction="none").mean(-1)
    n_valid = has_gt.sum().clamp_min(1).float()
    mask_loss = (mask_per * has_gt).sum() / n_valid
    conf_loss = (conf_per * has_gt).sum() / n_valid
    total = mask_weight * mask_loss + conf_weight * conf_loss
    return total, {
        "mask": mask_loss.detach(),
        "conf": conf_loss.detach(),
        "assignment": assign,
        "num_targets": counts,
    }


def paintnet_mask_loss(
    segments: torch.Tensor,
    mask_logits: torch.Tensor,
    conf_logits: torch.Tensor,
    gt: torch.Tensor,
    gt_lengths: torch.Tensor,
    gt_stroke: torch.Tensor,
    alpha: float = 0.5,
    legacy_start_velocity: bool = False,
    mask_weight: float = 1.0,
    conf_weight: float = 1.0,
) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """The ``kind="masks"`` training loss: PaintNet's ``L_y2s + α·L_b2e`` plus the path masks.

    Returns the total and the detached terms ``y2s``, ``b2e``, ``mask``, ``conf`` for logging.
    """
    from paintnet.losses.paintnet import paintnet_loss

    seg_loss, terms = paintnet_loss(
        segments, gt, gt_lengths, alpha=alpha, legacy_start_velocity=legacy_start_velocity
    )
    m_loss, m_terms = path_mask_loss(
        mask_logits, conf_logits, segments, gt, gt_lengths, gt_stroke, mask_weight, conf_weight
    )
    return seg_loss + m_loss, {**terms, "mask": m_terms["mask"], "conf": m_terms["conf"]}
