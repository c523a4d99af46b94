"""Multi-path regression baseline (paper §VI-A): whole strokes of a fixed length.

The model predicts ``T`` strokes of ``P`` poses; the loss is the symmetric Chamfer between
predicted and GT strokes, each stroke one flat ``6P`` vector (the segment Chamfer with λ = P).
:func:`strokes_to_fixed` turns a program's ragged strokes into that fixed shape.
"""

from __future__ import annotations

import logging

import numpy as np
import torch

from paintnet.losses.paintnet import segment_chamfer

log = logging.getLogger(__name__)


def multipath_loss(
    pred: torch.Tensor,
    gt_strokes: torch.Tensor,
    gt_lengths: torch.Tensor,
    reduction: str = "mean",
) -> torch.Tensor:
    """Chamfer over whole strokes: ``pred`` ``(B, T, P, 6)``, ``gt_strokes`` ``(B, T_max, P, 6)`` padded,
    ``gt_lengths`` ``(B,)`` true stroke counts."""
    return segment_chamfer(pred, gt_strokes, gt_lengths, reduction=reduction)


def resample_to_count(poses: np.ndarray, num: int) -> np.ndarray:
    """``num`` poses equally spaced in arc length along one stroke ``(n, 6)``.

    Positions are interpolated linearly; directions are interpolated, re-normalised and given the
    interpolated length, so unit (mm space) or ``weight_orient`` (normalised space) lengths survive.
    A stroke of one pose, or of zero length, repeats its first pose.
    """
    poses = np.asarray(poses, dtype=np.float64)
    if poses.ndim != 2 or poses.shape[1] != 6 or len(poses) == 0:
        raise ValueError(f"a stroke must be a non-empty (n, 6) array, got {poses.shape}")
    seg = np.linalg.norm(np.diff(poses[:, :3], axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if len(poses) == 1 or s[-1] <= 0:
        return np.repeat(poses[:1], num, axis=0)
    t = np.linspace(0.0, s[-1], num)
    j = np.clip(np.searchsorted(s, t, side="right") - 1, 0, len(poses) - 2)
    span = s[j + 1] - s[j]
    w = np.divide(t - s[j], span, out=np.zeros_like(t), where=span > 0)[:, None]
    a, b = poses[j], poses[j + 1]
    out = a + w * (b - a)
    length = (1 - w) * np.linalg.norm(a[:, 3:], axis=1, keepdims=True) + w * np.linalg.norm(
        b[:, 3:], axis=1, keepdims=True
    )
    norm = np.linalg.norm(out[:, 3:], axis=1, keepdims=True)
    fallback = a[:, 3:]
    out[:, 3:] = np.where(norm > 1e-12, out[:, 3:] / np.maximum(norm, 1e-12) * length, fallback)
    return out


def strokes_to_fixed(
    poses: np.ndarray, stroke_index: np.ndarray, num_strokes: int, stroke_points: int
) -> tuple[np.ndarray, int]:
    """GT strokes resampled to ``stroke_points`` poses each, padded to ``num_strokes``.

    Args:
        poses: ``(M, 6)`` poses, strokes contiguous. stroke_index: ``(M,)`` stroke of each pose.
        num_strokes: output capacity T; when a program has more strokes, the longest T (by path
            length) are kept in their original order and the rest dropped (logged).

    Returns:
        ``(strokes (num_strokes, stroke_points, 6) float32, zero padded; count)``.
    """
    poses = np.asarray(poses)
    stroke_index = np.asarray(stroke_index)
    out = np.zeros((num_strokes, stroke_points, 6), dtype=np.float32)
    if len(poses) == 0:
        return out, 0
    bounds = np.flatnonzero(np.diff(stroke_index) != 0) + 1
    chunks = np.split(poses, bounds)
    if len(chunks) > num_strokes:
        lengths = [np.linalg.norm(np.diff(c[:, :3], axis=0), axis=1).sum() for c in chunks]
        keep = np.sort(np.argsort(lengths, kind="stable")[::-1][:num_strokes])
        log.warning(
            "%d strokes exceed the model's %d; dropping the %d shortest",
            len(chunks),
            num_strokes,
            len(chunks) - num_strokes,
        )
        chunks = [chunks[i] for i in keep]
    for i, c in enumerate(chunks):
        out[i] = resample_to_count(c, stroke_points)
    return out, len(chunks)


def strokes_to_fixed_batch(
    items: list[tuple[np.ndarray, np.ndarray]], num_strokes: int, stroke_points: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """Batch helper: list of ``(poses, stroke_index)`` → ``(B, T, P, 6)`` tensor and ``(B,)`` counts."""
    fixed = [strokes_to_fixed(p, s, num_strokes, stroke_points) for p, s in items]
    strokes = torch.from_numpy(np.stack([f[0] for f in fixed]))
    counts = torch.tensor([f[1] for f in fixed], dtype=torch.long)
    return strokes, counts
