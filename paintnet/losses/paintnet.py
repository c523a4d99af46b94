"""PaintNet's training losses (paper eqs. (1)–(2)) and the pose-wise Chamfer behind PCD.

All inputs live in the normalised 6-D space (positions / scale, directions × ``weight_orient``),
so the orientation weight is already inside every distance. Ragged GT sets come padded with
explicit lengths.

Loss scale: the reference multiplies every Chamfer term by 100; the paper does not. We follow the
paper (``scale=1``): Adam is invariant to a constant loss scale (up to its ``eps``), the loss is
computed in float32 even under bf16 autocast, and unscaled values match the paper's formulas and
PCD (``PCD = 1e4 · pose_chamfer``). ``paintnet_loss(scale=100)`` reproduces the reference's logged
magnitudes when comparing curves.
"""

from __future__ import annotations

import torch

from paintnet.losses.chamfer import chamfer_terms, length_mask, reduce_batch


def _check_segments(name: str, t: torch.Tensor) -> None:
    if t.ndim != 4 or t.shape[-1] != 6:
        raise ValueError(f"{name} must be (B, K, L, 6), got {tuple(t.shape)}")


def segment_chamfer(
    pred: torch.Tensor,
    gt: torch.Tensor,
    gt_lengths: torch.Tensor,
    reduction: str = "mean",
    pred_lengths: torch.Tensor | None = None,
) -> torch.Tensor:
    """L_y2s, eq. (1): symmetric Chamfer between segments as flat 6λ-vectors.

    ``(1/K*) Σ_y min_s |y − s|² + (1/K) Σ_s min_y |s − y|²`` per sample, squared Euclidean, with K
    the true GT count; ``reduction`` over the batch (``"mean"`` skips samples without GT).

    Args:
        pred: ``(B, K*, λ, 6)`` predictions. gt: ``(B, S_max, λ, 6)`` padded GT segments.
        gt_lengths: ``(B,)`` true GT segment counts. pred_lengths: optional, for padded predictions.
    """
    _check_segments("pred", pred)
    _check_segments("gt", gt)
    if pred.shape[2] != gt.shape[2]:
        raise ValueError(f"pred has λ={pred.shape[2]} but gt has λ={gt.shape[2]}")
    a, b, valid = chamfer_terms(pred.flatten(2), gt.flatten(2), pred_lengths, gt_lengths)
    return reduce_batch(a + b, valid, reduction)


def begin_end_features(
    pred: torch.Tensor, legacy_start_velocity: bool = False
) -> tuple[torch.Tensor, torch.Tensor]:
    """Begin ``b_k = [pose_1, p_2 − p_1]`` and end ``e_k = [pose_λ, p_λ − p_{λ−1}]`` ``(B, K, 9)``.

    ``legacy_start_velocity=True`` reproduces the reference code, whose end feature reuses the
    *start* velocity ``p_2 − p_1`` ([PaintNet-code] in docs/REFERENCES.md); it exists only for
    comparisons.
    """
    _check_segments("pred", pred)
    if pred.shape[2] < 2:
        raise ValueError("the attraction loss needs segments of at least 2 poses (λ >= 2)")
    v_start = pred[:, :, 1, :3] - pred[:, :, 0, :3]
    v_end = v_start if legacy_start_velocity else pred[:, :, -1, :3] - pred[:, :, -2, :3]
    begin = torch.cat([pred[:, :, 0], v_start], dim=-1)
    end = torch.cat([pred[:, :, -1], v_end], dim=-1)
    return begin, end


def attraction_loss(
    pred: torch.Tensor,
    legacy_start_velocity: bool = False,
    reduction: str = "mean",
    pred_lengths: torch.Tensor | None = None,
) -> torch.Tensor:
    """L_b2e, eq. (2): pull segment beginnings onto *other* segments' ends.

    ``1/(2K*) { Σ_k min_{j≠k} |b_k − e_j|² + Σ_k min_{j≠k} |e_k − b_j|² }`` per sample, where j ≠ k
    takes the nearest *other* segment (the reference's "avoid in-sequence collapsing"). The
    reference code's value is twice this (it divides each sum by K* alone).
    """
    begin, end = begin_end_features(pred, legacy_start_velocity)
    a, b, valid = chamfer_terms(
        begin, end, pred_lengths, pred_lengths, exclude_diagonal=True, normalize="sum"
    )
    k = length_mask(pred_lengths, pred.shape[1], pred.shape[0], pred.device).sum(1)
    per_sample = (a + b) / (2 * k.clamp_min(1).to(a.dtype))
    return reduce_batch(per_sample, valid, reduction)


def paintnet_loss(
    pred: torch.Tensor,
    gt: torch.Tensor,
    gt_lengths: torch.Tensor,
    alpha: float = 0.5,
    legacy_start_velocity: bool = False,
    scale: float = 1.0,
    *,
    pose_weight: float = 0.0,
    gt_poses: torch.Tensor | None = None,
    gt_num_poses: torch.Tensor | None = None,
) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """Total ``L = scale · (L_y2s + α · L_b2e + β · L_pose)``, batch-mean; and the detached terms.

    For λ = 1 (point-wise baseline) there is no attraction term: ``b2e`` is 0 and ``alpha`` unused.
    ``pose_weight`` β > 0 adds the pose-wise Chamfer that PCD measures (:func:`pose_chamfer` of
    the flattened predicted poses against every GT pose ``gt_poses`` ``(B, M, 6)``, lengths
    ``gt_num_poses``). The paper trains without it (β = 0, the default); it is a departure that
    only the ``cpu`` preset takes (docs/TRAINING.md).
    """
    y2s = segment_chamfer(pred, gt, gt_lengths)
    if pred.shape[2] >= 2 and alpha != 0:
        b2e = attraction_loss(pred, legacy_start_velocity)
    else:
        b2e = y2s.new_zeros(())
    terms = {"y2s": (scale * y2s).detach(), "b2e": (scale * b2e).detach()}
    total = y2s + alpha * b2e
    if pose_weight > 0:
        if gt_poses is None:
            raise ValueError("pose_weight > 0 needs gt_poses")
        pose = pose_chamfer(pred.flatten(1, 2), gt_poses, gt_num_poses)
        total = total + pose_weight * pose
        terms["pose"] = (scale * pose).detach()
    return scale * total, terms


def pose_chamfer(
    pred_poses: torch.Tensor,
    gt_poses: torch.Tensor,
    gt_lengths: torch.Tensor | None,
    pred_lengths: torch.Tensor | None = None,
    reduction: str = "mean",
) -> torch.Tensor:
    """Pose-wise Chamfer (PCD before its 10⁴ factor, paper §V-B), 6-D squared Euclidean.

    ``mean_pred min_gt |p − g|² + mean_gt min_pred |g − p|²`` per sample. For segment predictions
    pass ``pred.flatten(1, 2)`` (overlapping duplicates kept, as in the paper) and all GT poses.
    """
    if pred_poses.ndim != 3 or gt_poses.ndim != 3:
        raise ValueError("pose_chamfer expects (B, P, D) and (B, M, D) tensors")
    a, b, valid = chamfer_terms(pred_poses, gt_poses, pred_lengths, gt_lengths)
    return reduce_batch(a + b, valid, reduction)
