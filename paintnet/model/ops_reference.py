"""Slow, obvious FPS and ball query in the style of the original PointNet++ port.

They exist to check :mod:`paintnet.model.ops` (tests compare indices exactly) and as the "naive"
side of ``benchmarks/bench_train_step.py``: a Python loop over a dense distance tensor for FPS and
a full sort of the ``(B, S, N)`` distance block for the ball query, as in the authors' code — but
deterministic (fixed start) and with the fast versions' distance
(:func:`~paintnet.model.ops.sq_dist`, summed in the fixed order x, y, z).
"""

from __future__ import annotations

import torch

from paintnet.model.ops import sq_dist


@torch.no_grad()
def fps_reference(points: torch.Tensor, npoint: int, start: int = 0) -> torch.Tensor:
    """FPS of ``(B, N, 3)`` points → int64 ``(B, npoint)``; one Python iteration per centre."""
    batch, n, _ = points.shape
    centroids = torch.zeros(batch, npoint, dtype=torch.long)
    distance = torch.full((batch, n), float("inf"), dtype=points.dtype)
    farthest = torch.full((batch,), start, dtype=torch.long)
    rows = torch.arange(batch)
    for i in range(npoint):
        centroids[:, i] = farthest
        centroid = points[rows, farthest, :].view(batch, 1, 3)
        dist = sq_dist(points, centroid)
        mask = dist < distance
        distance[mask] = dist[mask]
        farthest = torch.max(distance, -1)[1]
    return centroids


@torch.no_grad()
def ball_query_reference(
    points: torch.Tensor, centers: torch.Tensor, radius: float, nsample: int
) -> torch.Tensor:
    """Ball query by sorting the masked index of every point: ``(B, S, nsample)`` int64."""
    batch, n, _ = points.shape
    s = centers.shape[1]
    d = sq_dist(points[:, None, :, :], centers[:, :, None, :])  # (B, S, N) dense
    r2 = torch.tensor(float(radius) ** 2, dtype=points.dtype)
    idx = torch.arange(n, dtype=torch.long).view(1, 1, n).repeat(batch, s, 1)
    idx[d > r2] = n
    idx = idx.sort(dim=-1)[0][:, :, :nsample]
    if idx.shape[-1] < nsample:
        idx = torch.cat([idx, idx.new_full((batch, s, nsample - idx.shape[-1]), n)], dim=-1)
    first = idx[:, :, :1]
    first = torch.where(first == n, d.argmin(dim=-1, keepdim=True), first)
    return torch.where(idx == n, first.expand_as(idx), idx)
