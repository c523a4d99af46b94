"""Preprocessed samples in memory with their cached PointNet++ neighbourhoods, batched for the model.

Training, validation, evaluation and the experiments all feed the model from a :class:`SampleSet`:
the input clouds never change, so each sample's neighbourhoods are computed once (one batched
numba call in :func:`load_samples`) and stacked per batch.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from paintnet.data.dataset import PaintNetDataset, collate_samples
from paintnet.model.build import SAGroups, compute_groups
from paintnet.model.config import ModelConfig


@dataclass
class SampleSet:
    """Preprocessed samples in memory plus their cached neighbourhoods."""

    items: list[dict[str, Any]]
    groups: list[SAGroups]

    def __len__(self) -> int:
        return len(self.items)

    @property
    def names(self) -> list[str]:
        return [f"{it['category']}/{it['name']}" for it in self.items]

    def batch(self, indices: list[int], device: torch.device) -> dict[str, Any]:
        """Collated tensors on ``device`` plus ``groups`` (and fixed strokes when items hold them)."""
        items = [self.items[i] for i in indices]
        out = collate_samples(items)
        for k in ("points", "segments", "num_segments", "poses", "num_poses"):
            out[k] = out[k].to(device)
        out["groups"] = SAGroups.stack([self.groups[i] for i in indices]).to_torch(device)
        if "fixed_strokes" in items[0]:
            out["fixed_strokes"] = torch.from_numpy(
                np.stack([it["fixed_strokes"] for it in items])
            ).to(device)
            out["num_fixed"] = torch.tensor([it["num_fixed"] for it in items], device=device)
        return out


def load_samples(ds: PaintNetDataset, indices: list[int], model_cfg: ModelConfig) -> SampleSet:
    """Preprocess ``ds[indices]`` and compute their groups (one batched numba call)."""
    items = [ds[i] for i in indices]
    if not items:
        return SampleSet([], [])
    pts = np.stack([it["points"] for it in items]).astype(np.float32)
    batched = compute_groups(pts, model_cfg)
    groups = [batched.sample(i) for i in range(len(items))]
    return SampleSet(items, groups)
