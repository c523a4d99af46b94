"""Masked Chamfer distance over padded batches: argmin without gradient, then an exact gather.

``min_j |x_i − y_j|²`` has the gradient of the selected pair only, so finding ``j*`` needs no
autograd at all: the nearest index is found under ``no_grad`` (chunked matmul distances, never a
``(B, P, Q)`` graph), then ``|x_i − y_{j*}|²`` is recomputed exactly from the gathered rows with
autograd. Same value and gradient as ``cdist(...).min()`` (up to exact ties), ~3× faster and far
lighter on memory (docs/BENCHMARKS.md, Chamfer losses).

Distances are squared Euclidean; padded rows are excluded through explicit lengths; reductions are
left to the caller. The search runs in float32 (float64 if the input is) even inside a bf16
autocast region.
"""

from __future__ import annotations

import torch

CHUNK_ELEMS = 1 << 22
"""Largest ``(B, p, Q)`` distance block the nearest-neighbour search materialises."""


def length_mask(
    lengths: torch.Tensor | None, size: int, batch: int, device: torch.device
) -> torch.Tensor:
    """``(B, size)`` bool, True for the first ``lengths[b]`` rows (all True when ``lengths`` is None)."""
    if lengths is None:
        return torch.ones(batch, size, dtype=torch.bool, device=device)
    lengths = torch.as_tensor(lengths, device=device)
    return torch.arange(size, device=device)[None, :] < lengths.view(-1, 1)


@torch.no_grad()
def nearest_indices(
    x: torch.Tensor,
    y: torch.Tensor,
    x_valid: torch.Tensor | None = None,
    y_valid: torch.Tensor | None = None,
    exclude_diagonal: bool = False,
    chunk_elems: int = CHUNK_ELEMS,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Nearest valid neighbour in both directions from *one* distance matrix.

    Args:
        x: ``(B, P, D)``; y: ``(B, Q, D)``; ``*_valid``: ``(B, P)`` / ``(B, Q)`` bool masks.
        exclude_diagonal: forbid pairing row ``i`` of x with row ``i`` of y (the paper's j ≠ k).

    Returns:
        ``(x_to_y (B, P), y_to_x (B, Q))`` int64; rows with no admissible neighbour get 0
        (callers mask them out).

    The squared distances come from one ``bmm`` of augmented rows ``[-2x, |x|², 1]·[y, 1, |y|²]``
    into a reused buffer, chunked over P; the column minimum is carried across chunks. Padded
    rows get a huge finite ``|·|²`` so they never win (and never produce NaN).
    """
    batch, p, dim = x.shape
    q = y.shape[1]
    dtype = torch.float64 if torch.float64 in (x.dtype, y.dtype) else torch.float32
    dev = x.device
    inf = float("inf")
    big = torch.finfo(dtype).max / 8  # masked rows: finite, so the product never makes NaN
    with torch.autocast(device_type=dev.type, enabled=False):
        xf, yf = x.detach().to(dtype), y.detach().to(dtype)
        x2, y2 = (xf * xf).sum(-1, keepdim=True), (yf * yf).sum(-1, keepdim=True)
        if x_valid is not None:
            x2 = x2.masked_fill(~x_valid[..., None], big)
        if y_valid is not None:
            y2 = y2.masked_fill(~y_valid[..., None], big)
        xa = torch.cat([-2.0 * xf, x2, torch.ones_like(x2)], -1)
        ya_t = torch.cat([yf, torch.ones_like(y2), y2], -1).transpose(1, 2).contiguous()
        step = max(1, min(p, chunk_elems // max(1, batch * q)))
        buf = torch.empty(batch * step * q, dtype=dtype, device=dev)
        idx_xy = torch.empty(batch, p, dtype=torch.long, device=dev)
        best_yx = torch.full((batch, q), inf, dtype=dtype, device=dev)
        idx_yx = torch.zeros(batch, q, dtype=torch.long, device=dev)
        for i0 in range(0, p, step):
            n = min(step, p - i0)
            d = buf[: batch * n * q].view(batch, n, q)
            torch.bmm(xa[:, i0 : i0 + n], ya_t, out=d)  # |x|² + |y|² − 2 x·y
            if exclude_diagonal:
                r = torch.arange(i0, i0 + n, device=dev)
                r = r[r < q]
                d[:, r - i0, r] = inf
            idx_xy[:, i0 : i0 + n] = d.min(dim=-1).indices
            col_val, col_idx = d.min(dim=-2)
            better = col_val < best_yx
            best_yx = torch.where(better, col_val, best_yx)
            idx_yx = torch.where(better, col_idx + i0, idx_yx)
    return idx_xy, idx_yx


def nearest_index(
    x: torch.Tensor,
    y: torch.Tensor,
    y_valid: torch.Tensor | None = None,
    exclude_diagonal: bool = False,
    chunk_elems: int = CHUNK_ELEMS,
) -> torch.Tensor:
    """Index ``(B, P)`` of the nearest valid row of ``y`` for each row of ``x`` (one direction)."""
    return nearest_indices(x, y, None, y_valid, exclude_diagonal, chunk_elems)[0]


def _gather_sq_dist(x: torch.Tensor, y: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """``|x_i − y_{idx_i}|²`` computed exactly from the gathered rows (this carries the gradient)."""
    nearest = torch.gather(y, 1, idx[..., None].expand(-1, -1, y.shape[-1]))
    diff = x - nearest
    return (diff * diff).sum(-1)


def nearest_sq_dist(
    x: torch.Tensor,
    y: torch.Tensor,
    y_lengths: torch.Tensor | None = None,
    exclude_diagonal: bool = False,
) -> torch.Tensor:
    """``(B, P)`` squared distance from each row of ``x`` to its nearest valid row of ``y`` (with grad)."""
    y_valid = None
    if y_lengths is not None:
        y_valid = length_mask(y_lengths, y.shape[1], y.shape[0], y.device)
    return _gather_sq_dist(x, y, nearest_index(x, y, y_valid, exclude_diagonal))


def chamfer_terms(
    x: torch.Tensor,
    y: torch.Tensor,
    x_lengths: torch.Tensor | None = None,
    y_lengths: torch.Tensor | None = None,
    exclude_diagonal: bool = False,
    normalize: str = "mean",
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Both directed Chamfer terms per sample.

    Args:
        x: ``(B, P, D)``; y: ``(B, Q, D)``; lengths: true row counts (None = all rows).
        exclude_diagonal: the nearest neighbour of row ``i`` may not be row ``i`` of the other set.
        normalize: ``"mean"`` divides each directed sum by its own set's length, ``"sum"`` does not.

    Returns:
        ``(x_to_y (B,), y_to_x (B,), valid (B,) bool)``; samples with an empty set (or, with
        ``exclude_diagonal``, fewer than 2 rows) have zero terms and ``valid`` False.
    """
    batch = x.shape[0]
    xm = length_mask(x_lengths, x.shape[1], batch, x.device)
    ym = length_mask(y_lengths, y.shape[1], batch, y.device)
    nx, ny = xm.sum(1), ym.sum(1)
    need = 2 if exclude_diagonal else 1
    valid = (nx >= need) & (ny >= need)
    idx_xy, idx_yx = nearest_indices(
        x,
        y,
        xm if x_lengths is not None else None,
        ym if y_lengths is not None else None,
        exclude_diagonal,
    )
    dx, dy = _gather_sq_dist(x, y, idx_xy), _gather_sq_dist(y, x, idx_yx)
    zero = dx.new_zeros(())
    sx = torch.where(xm & valid[:, None], dx, zero).sum(1)
    sy = torch.where(ym & valid[:, None], dy, zero).sum(1)
    if normalize == "mean":
        sx = sx / nx.clamp_min(1).to(sx.dtype)
        sy = sy / ny.clamp_min(1).to(sy.dtype)
    elif normalize != "sum":
        raise ValueError(f"normalize must be 'mean' or 'sum', got {normalize!r}")
    return sx, sy, valid


def reduce_batch(per_sample: torch.Tensor, valid: torch.Tensor, reduction: str) -> torch.Tensor:
    """``"mean"`` over valid samples, ``"sum"``, or ``"none"`` (per sample, 0 where invalid)."""
    if reduction == "none":
        return per_sample
    if reduction == "sum":
        return per_sample.sum()
    if reduction == "mean":
        return per_sample.sum() / valid.sum().clamp_min(1).to(per_sample.dtype)
    raise ValueError(f"reduction must be 'mean', 'sum' or 'none', got {reduction!r}")
