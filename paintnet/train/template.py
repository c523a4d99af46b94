"""Template initialisation of the output layer: start from a real expert program, not noise.

A freshly initialised PointNet++ head predicts K* segments scattered around the origin, and the
set losses need many hundred epochs just to spread them over the part (the paper trains 1200
epochs on a GPU). Setting the output layer's bias to the segments of a *medoid* training program
(the one closest, in pose Chamfer, to all others) and shrinking its weights makes the first
prediction a plausible program for every input; training then only learns how parts differ.
This is a departure from the paper (which uses the default initialisation) and is opt-in through
``TrainConfig.head_init = "template"``; the CPU presets use it.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from torch import nn

log = logging.getLogger(__name__)

HEAD_INITS = ("default", "template")
WEIGHT_SHRINK = 0.1
"""Factor on the output layer's weights: the input-dependent part starts small."""
_DIRECTION_TANH = 0.5
"""Raw direction = atanh(0.5·d): tanh gives 0.5·d, which normalises back to d, with slope left."""


def _subsample(poses: np.ndarray, n: int) -> np.ndarray:
    if len(poses) <= n:
        return poses
    return poses[np.round(np.linspace(0, len(poses) - 1, n)).astype(np.int64)]


def medoid_index(
    pose_sets: Sequence[np.ndarray], max_poses: int = 256, max_programs: int = 128
) -> int:
    """Index of the program with the smallest summed pose Chamfer to all the others.

    The Chamfer uses plain (not squared) distances, so one odd program does not pull the
    choice towards itself: on a line of programs it picks the median one. The cost is
    quadratic in the number of programs, so beyond ``max_programs`` the medoid is taken among
    ``max_programs`` evenly spaced ones (1000 parts would otherwise take ~15 min on one core).
    """
    if len(pose_sets) > max_programs:
        pick = np.round(np.linspace(0, len(pose_sets) - 1, max_programs)).astype(np.int64)
        return int(pick[medoid_index([pose_sets[i] for i in pick], max_poses, max_programs)])
    sets = [_subsample(np.asarray(p, dtype=np.float64), max_poses) for p in pose_sets]
    n = len(sets)
    if n == 1:
        return 0
    cost = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1, n):
            d = np.sqrt(((sets[i][:, None, :] - sets[j][None, :, :]) ** 2).sum(-1))
            cost[i, j] = cost[j, i] = d.min(1).mean() + d.min(0).mean()
    return int(np.argmin(cost.sum(1)))


def template_segments(
    items: Sequence[dict[str, Any]], num_segments: int, seed: int = 0
) -> tuple[np.ndarray, str]:
    """``(num_segments, L, 6)`` segments of the medoid training program (normalised space).

    A program with fewer segments than K* repeats some (duplicates cost nothing under a set
    loss); one with more keeps an evenly spread subset.
    """
    k = medoid_index([it["poses"] for it in items])
    segs = np.asarray(items[k]["segments"], dtype=np.float64)
    if len(segs) == 0:
        raise ValueError("the medoid training program has no segments")
    if len(segs) >= num_segments:
        idx = np.round(np.linspace(0, len(segs) - 1, num_segments)).astype(np.int64)
    else:
        rng = np.random.default_rng(seed)
        extra = rng.choice(len(segs), num_segments - len(segs), replace=True)
        idx = np.concatenate([np.arange(len(segs)), extra])
    return segs[idx], str(items[k].get("name", k))


def init_head_from_template(
    out_layer: nn.Linear, segments: np.ndarray, weight_orient: float
) -> None:
    """Make ``out_layer`` (rows laid out ``(K, L, 6)``) output ``segments`` for a zero feature."""
    k, lam, _ = segments.shape
    if out_layer.out_features != k * lam * 6:
        raise ValueError(f"output layer has {out_layer.out_features} rows, template {k * lam * 6}")
    raw = segments.copy()
    d = raw[..., 3:6] / weight_orient
    d /= np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-12)
    raw[..., 3:6] = np.arctanh(_DIRECTION_TANH * d)
    with torch.no_grad():
        out_layer.bias.copy_(torch.from_numpy(raw.reshape(-1)).to(out_layer.bias))
        out_layer.weight.mul_(WEIGHT_SHRINK)


def apply_head_init(model: nn.Module, items: Sequence[dict[str, Any]], seed: int) -> str | None:
    """Template-initialise ``model``'s segment head from training ``items``; returns the name."""
    head: Any = getattr(model, "head", None)
    out = getattr(head, "out", None)
    if not isinstance(out, nn.Linear) or getattr(head, "poses_per_item", 0) < 1:
        raise ValueError("template initialisation needs a segment head with an 'out' layer")
    segs, name = template_segments(items, head.items, seed)
    init_head_from_template(out, segs, head.weight_orient)
    log.info("output layer initialised from the medoid training program %s", name)
    return name
