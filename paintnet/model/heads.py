"""Regression head: global feature → a fixed number of pose sequences (segments or strokes).

Reference §3.2: ``fc1``/``fc2`` are ``Linear → BatchNorm1d → ReLU → Dropout``; then positions come
out linear and unbounded, directions through ``tanh``, normalised per pose and multiplied by
``weight_orient``, so each pose lives in the same normalised 6-D space as the ground truth. The
reference's two output layers (positions, directions) are one ``Linear`` here whose rows are split
— the same function family, one GEMM instead of two.

The normalisation is ``v / sqrt(|v|² + eps²)``: unit length for any non-negligible ``v`` and, unlike
``F.normalize`` (which [PaintNet-code] uses), a bounded gradient at the zero vector. The whole
head, the ``tanh`` and the normalisation run in float32 even under bf16 autocast, so outputs are
always float32.
"""

from __future__ import annotations

import torch
from torch import nn


def normalize_directions(v: torch.Tensor, weight: float, eps: float) -> torch.Tensor:
    """Scale each 3-vector of ``v`` (last axis) to length ``weight``."""
    return v * (weight * torch.rsqrt((v * v).sum(-1, keepdim=True) + eps * eps))


class PoseSequenceHead(nn.Module):
    """``(B, C)`` → ``(B, items, poses_per_item, 6)``."""

    def __init__(
        self,
        c_in: int,
        hidden: tuple[int, ...],
        dropout: float,
        items: int,
        poses_per_item: int,
        weight_orient: float,
        eps: float = 1e-6,
    ):
        super().__init__()
        layers: list[nn.Module] = []
        c = c_in
        for h in hidden:
            layers += [nn.Linear(c, h), nn.BatchNorm1d(h), nn.ReLU(), nn.Dropout(dropout)]
            c = h
        self.mlp = nn.Sequential(*layers)
        self.items = items
        self.poses_per_item = poses_per_item
        self.weight_orient = weight_orient
        self.eps = eps
        self.out = nn.Linear(c, items * poses_per_item * 6)

    def forward(self, feat: torch.Tensor) -> torch.Tensor:
        # The head runs in float32 even under autocast: its GEMMs have M = batch size, so bf16
        # saves nothing, while casting the output layer's 16 M weights (K* = 666) every step
        # costs time, and its BatchNorms centre over the batch, amplifying rounding errors.
        with torch.autocast(device_type=feat.device.type, enabled=False):
            raw = self.out(self.mlp(feat.float()))
        raw = raw.view(feat.shape[0], self.items, self.poses_per_item, 6)
        pos = raw[..., :3]
        dirs = normalize_directions(torch.tanh(raw[..., 3:]), self.weight_orient, self.eps)
        return torch.cat([pos, dirs], dim=-1)
