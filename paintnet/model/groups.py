"""Precomputed PointNet++ neighbourhoods (FPS centres + ball-query neighbours per SA level).

A training sample's input cloud never changes, so its neighbourhoods need computing only once:
the dataset (or a cache) calls :func:`compute_groups` per sample, the collate function stacks them
with :meth:`SAGroups.stack`, and ``model(points, groups=groups)`` skips FPS and ball query, which
are a large share of a CPU step otherwise. The indices are deterministic (FPS starts at
``fps_start``), so a cached and an uncached forward give the same result.

Level ``l``'s indices point into level ``l``'s *input* points: the raw cloud for level 0, the
previous level's centres afterwards.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from paintnet.model.config import EncoderConfig, ModelConfig
from paintnet.model.ops import ball_query, ball_query_numba, farthest_point_sample, fps_numba

Array = np.ndarray | torch.Tensor


@dataclass(frozen=True, eq=False)
class SAGroups:
    """Index arrays per sampled SA level: ``centers[l]`` ``([B,] S_l)``, ``neighbors[l]`` ``([B,] S_l, ns_l)``.

    Arrays are numpy (int32, compact for caching) or torch (int64, ready for the model); a single
    sample has no batch axis.
    """

    centers: tuple[Array, ...]
    neighbors: tuple[Array, ...]

    @property
    def batched(self) -> bool:
        return self.centers[0].ndim == 2 if self.centers else False

    @property
    def batch_size(self) -> int:
        return int(self.centers[0].shape[0]) if self.batched else 1

    @classmethod
    def stack(cls, items: Sequence[SAGroups]) -> SAGroups:
        """Stack per-sample groups (as numpy or torch, unbatched) into one batch."""
        if not items:
            raise ValueError("cannot stack an empty list of SAGroups")
        torch_in = isinstance(items[0].centers[0], torch.Tensor)
        stack: Any = torch.stack if torch_in else np.stack
        levels = len(items[0].centers)
        if any(len(g.centers) != levels or g.batched for g in items):
            raise ValueError("SAGroups.stack needs unbatched groups with the same number of levels")
        centers = tuple(stack([g.centers[i] for g in items]) for i in range(levels))
        neighbors = tuple(stack([g.neighbors[i] for g in items]) for i in range(levels))
        return cls(centers, neighbors)

    def sample(self, i: int) -> SAGroups:
        """The groups of batch element ``i`` (unbatched)."""
        return SAGroups(tuple(c[i] for c in self.centers), tuple(n[i] for n in self.neighbors))

    def to_torch(self, device: torch.device | str = "cpu") -> SAGroups:
        """int64 torch tensors on ``device`` (no copy when already there)."""

        def conv(a: Array) -> torch.Tensor:
            t = a if isinstance(a, torch.Tensor) else torch.from_numpy(np.asarray(a))
            return t.to(device=device, dtype=torch.long)

        return SAGroups(tuple(map(conv, self.centers)), tuple(map(conv, self.neighbors)))

    def to_numpy(self) -> SAGroups:
        """Compact int32 numpy arrays (for datasets, caches and worker transfer)."""

        def conv(a: Array) -> np.ndarray:
            if isinstance(a, torch.Tensor):
                a = a.detach().cpu().numpy()
            return np.asarray(a, dtype=np.int32)

        return SAGroups(tuple(map(conv, self.centers)), tuple(map(conv, self.neighbors)))

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Flat dict of numpy arrays (``centers_0``, ``neighbors_0``, …) for ``np.savez``."""
        g = self.to_numpy()
        out = {f"centers_{i}": np.asarray(c) for i, c in enumerate(g.centers)}
        out.update({f"neighbors_{i}": np.asarray(n) for i, n in enumerate(g.neighbors)})
        return out

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> SAGroups:
        """Inverse of :meth:`to_arrays`."""
        n = sum(1 for k in arrays if k.startswith("centers_"))
        return cls(
            tuple(np.asarray(arrays[f"centers_{i}"]) for i in range(n)),
            tuple(np.asarray(arrays[f"neighbors_{i}"]) for i in range(n)),
        )

    def check(self, encoder: EncoderConfig, batch: int | None = None) -> None:
        """Raise ``ValueError`` unless the shapes match ``encoder`` (and ``batch``)."""
        if len(self.centers) != len(encoder.levels) or len(self.neighbors) != len(encoder.levels):
            raise ValueError(
                f"groups have {len(self.centers)} levels, encoder has {len(encoder.levels)}"
            )
        lead = () if batch is None else (batch,)
        for lv, c, nb in zip(encoder.levels, self.centers, self.neighbors):
            want_c, want_n = (*lead, lv.npoint), (*lead, lv.npoint, lv.nsample)
            if (
                tuple(c.shape[-len(want_c) :]) != want_c
                or tuple(nb.shape[-len(want_n) :]) != want_n
            ):
                raise ValueError(
                    f"groups of shape {tuple(c.shape)}/{tuple(nb.shape)} do not match level "
                    f"npoint={lv.npoint}, nsample={lv.nsample} (batch {batch})"
                )


def _encoder_of(cfg: ModelConfig | EncoderConfig) -> tuple[EncoderConfig, str, int]:
    if isinstance(cfg, ModelConfig):
        return cfg.encoder, cfg.ops_backend, cfg.fps_start
    return cfg, "auto", 0


def compute_groups(
    points: Array,
    cfg: ModelConfig | EncoderConfig,
    backend: str | None = None,
    fps_start: int | None = None,
) -> SAGroups:
    """FPS centres and ball-query neighbours of every sampled SA level.

    Args:
        points: ``(N, 3)`` or ``(B, N, 3)`` normalised cloud; numpy gives int32 numpy groups
            (numba, unless ``backend="torch"``), a tensor gives int64 tensors on its device.
        cfg: the model (or encoder) config; its ``ops_backend`` and ``fps_start`` apply.
        backend: overrides ``cfg.ops_backend``.
        fps_start: overrides ``cfg.fps_start`` (the index FPS starts from).
    """
    encoder, cfg_backend, start = _encoder_of(cfg)
    backend = backend or cfg_backend
    start = start if fps_start is None else fps_start
    if isinstance(points, torch.Tensor):
        return _groups_torch(points, encoder, backend, start)
    arr = np.asarray(points)
    single = arr.ndim == 2
    xyz = np.ascontiguousarray(arr[None] if single else arr)
    if backend == "torch":
        groups = _groups_torch(torch.from_numpy(xyz), encoder, backend, start).to_numpy()
    else:
        centers, neighbors = [], []
        for lv in encoder.levels:
            if xyz.shape[1] < lv.npoint:
                raise ValueError(f"{xyz.shape[1]} points cannot give {lv.npoint} FPS centres")
            c = fps_numba(xyz, lv.npoint, start)
            ctr = np.take_along_axis(xyz, c[..., None], axis=1)
            nb = ball_query_numba(xyz, ctr, lv.radius, lv.nsample)
            centers.append(c.astype(np.int32))
            neighbors.append(nb.astype(np.int32))
            xyz = ctr
        groups = SAGroups(tuple(centers), tuple(neighbors))
    return groups.sample(0) if single else groups


def _groups_torch(
    points: torch.Tensor, encoder: EncoderConfig, backend: str, start: int
) -> SAGroups:
    xyz = points.detach()
    single = xyz.ndim == 2
    if single:
        xyz = xyz[None]
    centers, neighbors = [], []
    for lv in encoder.levels:
        if xyz.shape[1] < lv.npoint:
            raise ValueError(f"{xyz.shape[1]} points cannot give {lv.npoint} FPS centres")
        c = farthest_point_sample(xyz, lv.npoint, start, backend)
        ctr = torch.gather(xyz, 1, c[..., None].expand(-1, -1, 3))
        nb = ball_query(xyz, ctr, lv.radius, lv.nsample, backend)
        centers.append(c)
        neighbors.append(nb)
        xyz = ctr
    groups = SAGroups(tuple(centers), tuple(neighbors))
    return groups.sample(0) if single else groups
