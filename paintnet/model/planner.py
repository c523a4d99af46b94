"""The PaintNet planner: PointNet++ encoder + pose-sequence head (paper §IV-B)."""

from __future__ import annotations

import torch
from torch import nn

from paintnet.model.config import ModelConfig
from paintnet.model.groups import SAGroups
from paintnet.model.heads import PoseSequenceHead
from paintnet.model.pointnet2 import PointNet2Encoder


class PaintNetPlanner(nn.Module):
    """``model(points (B, N, 3), groups=None)`` → ``(B, items, poses_per_item, 6)`` float32.

    ``items, poses_per_item`` is ``(K*, λ)`` for ``kind="segments"`` and
    ``(num_strokes, stroke_points)`` for ``kind="multipath"``; poses are in normalised space
    (positions unbounded, directions of length ``weight_orient``). Pass precomputed ``groups``
    (:func:`paintnet.model.groups.compute_groups`) to skip FPS and ball query.
    """

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.cfg = cfg
        self.encoder = PointNet2Encoder(cfg.encoder, cfg.ops_backend, cfg.fps_start)
        items, per_item = cfg.output_shape
        self.head = PoseSequenceHead(
            cfg.encoder.out_dim,
            cfg.hidden,
            cfg.dropout,
            items,
            per_item,
            cfg.weight_orient,
            cfg.direction_eps,
        )

    def forward(self, points: torch.Tensor, groups: SAGroups | None = None) -> torch.Tensor:
        return self.head(self.encoder(points, groups))

    def num_parameters(self) -> int:
        return sum(p.numel() for p in self.parameters())
