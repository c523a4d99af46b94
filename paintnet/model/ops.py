"""Farthest point sampling and ball query, the two neighbourhood ops of PointNet++.

Neither op carries a gradient, and for a fixed input cloud both give fixed indices, so training
computes them once per sample (:func:`paintnet.model.groups.compute_groups`) and reuses them every
epoch. Two backends give *identical* indices:

* ``numba``: compiled loops, parallel over the batch (serial for a single cloud, where waking a
  thread pool costs more than it gains), with an early exit in the ball query. On a CPU this is
  10–30× faster than any torch formulation (no dense ``(B, S, N)`` tensors).
* ``torch``: vectorised over the batch, runs on any device (the GPU path).

Semantics (those of [Pointnet2-pytorch] in docs/REFERENCES.md, made deterministic):

* FPS starts from index ``start`` (0 by default, never a random point), then repeatedly takes the
  point farthest from the chosen set; ties go to the lowest index.
* Ball query keeps, for each centre, the first ``nsample`` points *in index order* with squared
  distance ``<= radius²``, and fills missing slots with the first one found. A centre with no point
  within the radius (impossible for FPS centres, which belong to the cloud) gets its nearest point.

Squared distances are always ``dx*dx + dy*dy + dz*dz`` in the input precision, in that order, so the
backends agree bit for bit. The slow, obvious versions live in :mod:`paintnet.model.ops_reference`.
"""

from __future__ import annotations

import logging

import numba
import numpy as np
import torch

log = logging.getLogger(__name__)

BACKENDS = ("auto", "numba", "torch")


@numba.njit(cache=True)
def _fps_one(p: np.ndarray, npoint: int, start: int, out: np.ndarray) -> None:  # pragma: no cover
    n = p.shape[0]
    dist = np.full(n, np.inf, dtype=p.dtype)
    far = start
    for i in range(npoint):
        out[i] = far
        cx = p[far, 0]
        cy = p[far, 1]
        cz = p[far, 2]
        best = -1.0
        best_j = 0
        for j in range(n):
            dx = p[j, 0] - cx
            dy = p[j, 1] - cy
            dz = p[j, 2] - cz
            d = dx * dx + dy * dy + dz * dz
            if d < dist[j]:
                dist[j] = d
            dj = dist[j]
            if dj > best:
                best = dj
                best_j = j
        far = best_j


@numba.njit(parallel=True, cache=True)
def _fps_batch(
    points: np.ndarray, npoint: int, start: int, out: np.ndarray
) -> None:  # pragma: no cover
    for b in numba.prange(points.shape[0]):
        _fps_one(points[b], npoint, start, out[b])


@numba.njit(cache=True)
def _ball_query_one(
    p: np.ndarray, centers: np.ndarray, radius_sq: np.floating, nsample: int, out: np.ndarray
) -> None:  # pragma: no cover
    n = p.shape[0]
    for c in range(centers.shape[0]):
        cx = centers[c, 0]
        cy = centers[c, 1]
        cz = centers[c, 2]
        cnt = 0
        nearest = 0
        nearest_d = np.inf
        for j in range(n):
            dx = p[j, 0] - cx
            dy = p[j, 1] - cy
            dz = p[j, 2] - cz
            d = dx * dx + dy * dy + dz * dz
            if d <= radius_sq:
                out[c, cnt] = j
                cnt += 1
                if cnt == nsample:
                    break
            elif d < nearest_d:
                nearest_d = d
                nearest = j
        if cnt == 0:
            out[c, 0] = nearest
            cnt = 1
        for k in range(cnt, nsample):
            out[c, k] = out[c, 0]


@numba.njit(parallel=True, cache=True)
def _ball_query_batch(
    points: np.ndarray, centers: np.ndarray, radius_sq: np.floating, nsample: int, out: np.ndarray
) -> None:  # pragma: no cover
    for b in numba.prange(points.shape[0]):
        _ball_query_one(points[b], centers[b], radius_sq, nsample, out[b])


def _run_parallel(kernel, *args) -> None:
    """Run a ``parallel=True`` kernel with torch's thread budget, and keep that budget.

    Numba's OpenMP layer resets the process-wide OpenMP thread count when it starts, which would
    silently undo ``torch.set_num_threads`` (e.g. 1 thread per DDP worker); the count is
    restored afterwards, and numba uses no more threads than torch is allowed.
    """
    threads = torch.get_num_threads()
    numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))  # type: ignore[attr-defined]
    try:
        kernel(*args)
    finally:
        if torch.get_num_threads() != threads:
            torch.set_num_threads(threads)


def _as_batched_numpy(points: np.ndarray | torch.Tensor) -> tuple[np.ndarray, bool]:
    if isinstance(points, torch.Tensor):
        points = points.detach().cpu().numpy()
    arr = np.asarray(points)
    if arr.dtype not in (np.float32, np.float64):
        arr = arr.astype(np.float32)
    batched = arr.ndim == 3
    if not batched:
        arr = arr[None]
    if arr.ndim != 3 or arr.shape[-1] != 3:
        raise ValueError(f"points must be (N, 3) or (B, N, 3), got shape {np.shape(points)}")
    return np.ascontiguousarray(arr), batched


def fps_numba(points: np.ndarray, npoint: int, start: int = 0) -> np.ndarray:
    """Farthest point sampling of ``(B, N, 3)`` or ``(N, 3)`` points → int64 indices ``(B, npoint)``."""
    arr, batched = _as_batched_numpy(points)
    _check_fps(arr.shape[1], npoint, start)
    out = np.empty((arr.shape[0], int(npoint)), dtype=np.int64)
    if arr.shape[0] == 1:  # a parallel region costs more than it gains for one cloud
        _fps_one(arr[0], int(npoint), int(start), out[0])
    else:
        _run_parallel(_fps_batch, arr, int(npoint), int(start), out)
    return out if batched else out[0]


def ball_query_numba(
    points: np.ndarray, centers: np.ndarray, radius: float, nsample: int
) -> np.ndarray:
    """Ball query: ``(B, N, 3)`` points, ``(B, S, 3)`` centres → int64 indices ``(B, S, nsample)``."""
    arr, batched = _as_batched_numpy(points)
    ctr, _ = _as_batched_numpy(centers)
    ctr = ctr.astype(arr.dtype, copy=False)
    _check_bq(arr.shape[1], nsample)
    if ctr.shape[0] != arr.shape[0]:
        raise ValueError(f"points and centers batch sizes differ: {arr.shape[0]} vs {ctr.shape[0]}")
    r2 = arr.dtype.type(float(radius) ** 2)
    out = np.empty((arr.shape[0], ctr.shape[1], int(nsample)), dtype=np.int64)
    if arr.shape[0] == 1:
        _ball_query_one(arr[0], ctr[0], r2, int(nsample), out[0])
    else:
        _run_parallel(_ball_query_batch, arr, ctr, r2, int(nsample), out)
    return out if batched else out[0]


def sq_dist(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """``|a - b|²`` over the last axis (size 3), summed in the fixed order x, y, z."""
    d = a - b
    return d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1] + d[..., 2] * d[..., 2]


@torch.no_grad()
def fps_torch(points: torch.Tensor, npoint: int, start: int = 0) -> torch.Tensor:
    """Farthest point sampling on any device: ``(B, N, 3)`` → int64 ``(B, npoint)``."""
    batch, n, _ = points.shape
    _check_fps(n, npoint, start)
    out = torch.empty(batch, npoint, dtype=torch.long, device=points.device)
    dist = torch.full((batch, n), float("inf"), dtype=points.dtype, device=points.device)
    far = torch.full((batch,), start, dtype=torch.long, device=points.device)
    rows = torch.arange(batch, device=points.device)
    for i in range(npoint):
        out[:, i] = far
        d = sq_dist(points, points[rows, far][:, None, :])
        torch.minimum(dist, d, out=dist)
        far = dist.argmax(dim=1)  # first maximum on ties, like the numba loop
    return out


@torch.no_grad()
def ball_query_torch(
    points: torch.Tensor,
    centers: torch.Tensor,
    radius: float,
    nsample: int,
    chunk_elems: int = 1 << 24,
) -> torch.Tensor:
    """Ball query on any device: ``(B, N, 3)``, ``(B, S, 3)`` → int64 ``(B, S, nsample)``.

    Works on chunks of centres so the ``(B, s, N)`` distance block stays under ``chunk_elems``.
    """
    batch, n, _ = points.shape
    s = centers.shape[1]
    _check_bq(n, nsample)
    k = min(nsample, n)
    r2 = torch.tensor(float(radius) ** 2, dtype=points.dtype, device=points.device)
    order = torch.arange(n, device=points.device)
    step = max(1, chunk_elems // max(1, batch * n))
    out = torch.empty(batch, s, nsample, dtype=torch.long, device=points.device)
    for c0 in range(0, s, step):
        ctr = centers[:, c0 : c0 + step]
        d = sq_dist(points[:, None, :, :], ctr[:, :, None, :])  # (B, s, N)
        inside = d <= r2
        key = torch.where(inside, order, n)
        idx = key.topk(k, dim=-1, largest=False, sorted=True).values  # first k in index order
        first = idx[..., :1]
        empty = first == n
        if empty.any():
            first = torch.where(empty, d.argmin(dim=-1, keepdim=True), first)
        idx = torch.where(idx == n, first, idx)
        if k < nsample:
            idx = torch.cat([idx, first.expand(-1, -1, nsample - k)], dim=-1)
        out[:, c0 : c0 + step] = idx
    return out


def resolve_backend(backend: str, device: torch.device | str = "cpu") -> str:
    """``auto`` → ``numba`` for CPU tensors, ``torch`` elsewhere."""
    if backend not in BACKENDS:
        raise ValueError(f"ops backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "auto":
        return "numba" if torch.device(device).type == "cpu" else "torch"
    return backend


def farthest_point_sample(
    points: torch.Tensor, npoint: int, start: int = 0, backend: str = "auto"
) -> torch.Tensor:
    """FPS of a ``(B, N, 3)`` tensor with the chosen backend; returns int64 on ``points.device``."""
    if resolve_backend(backend, points.device) == "numba":
        return torch.from_numpy(fps_numba(points, npoint, start)).to(points.device)  # type: ignore[arg-type]
    return fps_torch(points.detach(), npoint, start)


def ball_query(
    points: torch.Tensor, centers: torch.Tensor, radius: float, nsample: int, backend: str = "auto"
) -> torch.Tensor:
    """Ball query of ``(B, N, 3)`` / ``(B, S, 3)`` tensors; returns int64 on ``points.device``."""
    if resolve_backend(backend, points.device) == "numba":
        idx = ball_query_numba(points, centers, radius, nsample)  # type: ignore[arg-type]
        return torch.from_numpy(idx).to(points.device)
    return ball_query_torch(points.detach(), centers.detach(), radius, nsample)


def _check_fps(n: int, npoint: int, start: int) -> None:
    if not 0 < npoint <= n:
        raise ValueError(f"FPS needs 0 < npoint <= number of points ({n}), got {npoint}")
    if not 0 <= start < n:
        raise ValueError(f"FPS start index {start} out of range for {n} points")


def _check_bq(n: int, nsample: int) -> None:
    if n < 1 or nsample < 1:
        raise ValueError(f"ball query needs points and nsample >= 1, got N={n}, nsample={nsample}")
