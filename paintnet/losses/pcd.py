"""Pose-wise Chamfer Distance (PCD), the paper's accuracy metric (§V-B).

Sources: [PaintNet], [PaintNet-code] and [MaskPlanner] in docs/REFERENCES.md.

``PCD = 10⁴ · [mean_pred min_gt |p − g|² + mean_gt min_pred |g − p|²]`` per part, squared
Euclidean in the normalised 6-D space (positions / scale, directions × 0.25). Predictions are
all predicted poses (segments flattened, overlapping duplicates kept, as the paper does); the
GT is *every* pose of the resampled expert trajectory — not only the poses that made it into
λ-segments — as MaskPlanner evaluates (the PaintNet code compared against segment-dropped,
non-overlapping GT).
"""

from __future__ import annotations

import numpy as np
import torch

from paintnet.losses.paintnet import pose_chamfer

PCD_SCALE = 1e4


def batch_pcd(pred: torch.Tensor, gt_poses: torch.Tensor, num_poses: torch.Tensor) -> torch.Tensor:
    """PCD ×10⁴ per part: ``pred`` ``(B, K, L, 6)``, ``gt_poses`` ``(B, M_max, 6)`` padded."""
    flat = pred.float().flatten(1, 2)
    return PCD_SCALE * pose_chamfer(flat, gt_poses.float(), num_poses, reduction="none")


def part_pcd(pred_poses: np.ndarray, gt_poses: np.ndarray) -> float:
    """PCD ×10⁴ of one part from plain arrays ``(P, 6)`` and ``(M, 6)`` (normalised space)."""
    p = torch.as_tensor(np.asarray(pred_poses, dtype=np.float64).reshape(1, -1, 6))
    g = torch.as_tensor(np.asarray(gt_poses, dtype=np.float64).reshape(1, -1, 6))
    return float(PCD_SCALE * pose_chamfer(p, g, None, reduction="none")[0])
