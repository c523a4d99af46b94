"""Path masks: the planner also says, for every predicted segment, which stroke it belongs to.

MaskPlanner's idea (a fixed number Q of *path queries*, each a soft mask over the K* predicted
segments plus a confidence that it is a real stroke), in our own form:

* **Per-segment logits from the segment itself.** The mask logit of segment k for query q is an
  MLP of ``[segment k's λ poses, a context vector of the part]`` — the segment's geometry (where it
  is, which way the gun points) decides its stroke, and the same weights serve every output slot,
  so the head does not depend on which of the K* slots a segment happens to occupy. The segment
  enters *detached*: the mask loss never moves the segments, only the Chamfer losses do.
* **Per-query confidence** from the global feature alone (how many strokes this part needs).
* Directions enter divided by ``weight_orient`` (unit length) so that both halves of a pose have
  comparable scale; positions also enter as Fourier features (:data:`FOURIER_OCTAVES`): on two
  overfit parts whose strokes differ only in height the masks separate in ~40 Adam steps with
  them and ~150 without.

Training matches queries to the expert's strokes by Hungarian matching
(:mod:`paintnet.losses.masks`); inference assigns each segment to its best confident query and
chains the segments of each path (:mod:`paintnet.postprocess.masks`).
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from torch import nn

from paintnet.model.config import ModelConfig
from paintnet.model.groups import SAGroups
from paintnet.model.planner import PaintNetPlanner

FOURIER_OCTAVES = 4
"""Sines and cosines of the positions at π·2^i, i < 4: a ReLU MLP draws sharp region borders
(which face, which pass) from them in far fewer steps than from raw coordinates."""


class PathMaskOutput(NamedTuple):
    """What a path-mask planner predicts for a batch."""

    segments: torch.Tensor
    """``(B, K*, λ, 6)`` normalised segments, as :class:`PaintNetPlanner` returns them."""
    mask_logits: torch.Tensor
    """``(B, K*, Q)``: logit that segment k belongs to path query q."""
    conf_logits: torch.Tensor
    """``(B, Q)``: logit that query q is one of the part's strokes."""


def _mlp(dims: tuple[int, ...]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for a, b in zip(dims[:-2], dims[1:-1]):
        layers += [nn.Linear(a, b), nn.ReLU()]
    layers.append(nn.Linear(dims[-2], dims[-1]))
    return nn.Sequential(*layers)


class PathMaskHead(nn.Module):
    """``(feat (B, C), segments (B, K, λ, 6))`` → ``mask_logits (B, K, Q)``, ``conf_logits (B, Q)``.

    No BatchNorm: the per-segment rows of one part are far from independent samples, and the
    head must behave the same in train and eval mode.
    """

    frequencies: torch.Tensor
    """π·2^k, k < FOURIER_OCTAVES, for the Fourier features of segment positions (not saved)."""

    def __init__(
        self,
        c_in: int,
        lambda_points: int,
        num_paths: int,
        weight_orient: float,
        hidden: int = 128,
        context: int = 64,
    ):
        super().__init__()
        self.num_paths = num_paths
        self.weight_orient = weight_orient
        self.context = _mlp((c_in, hidden, context))
        self.register_buffer(
            "frequencies", torch.pi * 2.0 ** torch.arange(FOURIER_OCTAVES), persistent=False
        )
        seg_dim = 6 * lambda_points + 2 * FOURIER_OCTAVES * 3 * lambda_points
        self.segment = _mlp((seg_dim + context, hidden, hidden, num_paths))
        self.confidence = _mlp((c_in, hidden, num_paths))

    def forward(
        self, feat: torch.Tensor, segments: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        with torch.autocast(device_type=feat.device.type, enabled=False):
            feat = feat.float()
            seg = segments.detach().float()
            b, k = seg.shape[:2]
            pos = seg[..., :3].flatten(2)
            angles = pos[..., None] * self.frequencies  # (B, K, 3λ, octaves)
            parts = [
                pos,
                (seg[..., 3:] / self.weight_orient).flatten(2),
                torch.sin(angles).flatten(2),
                torch.cos(angles).flatten(2),
                self.context(feat)[:, None, :].expand(b, k, -1),
            ]
            logits = self.segment(torch.cat(parts, dim=-1))
            conf = self.confidence(feat)
        return logits, conf


class PathMaskPlanner(PaintNetPlanner):
    """The PaintNet planner plus a :class:`PathMaskHead` (``kind="masks"``).

    ``model(points, groups)`` returns the segments alone, exactly like :class:`PaintNetPlanner`, so
    every consumer of segments (evaluation, PCD, template initialisation) works unchanged;
    ``model(points, groups, with_masks=True)`` returns a :class:`PathMaskOutput` (a keyword of
    ``forward``, so DistributedDataParallel sees the call).
    """

    def __init__(self, cfg: ModelConfig):
        super().__init__(cfg)
        self.mask_head = PathMaskHead(
            cfg.encoder.out_dim,
            cfg.lambda_points,
            cfg.num_paths,
            cfg.weight_orient,
            cfg.mask_hidden,
        )

    def forward(  # type: ignore[override]
        self, points: torch.Tensor, groups: SAGroups | None = None, with_masks: bool = False
    ) -> torch.Tensor | PathMaskOutput:
        feat = self.encoder(points, groups)
        segments = self.head(feat)
        if not with_masks:
            return segments
        logits, conf = self.mask_head(feat, segments)
        return PathMaskOutput(segments, logits, conf)
