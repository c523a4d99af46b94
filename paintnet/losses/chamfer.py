"""Masked Chamfer distance over padded batches: argmin without gradient, then an exact gather.

``min_j |x_i − y_j|²`` has the gradient of the selected pair only, so finding ``j*`` needs no
autograd at all: the nearest index is found under ``no_grad`` (chunked matmul distances, never a
``(B, P, Q)`` graph), then ``|x_i − y_{j*}|²`` is recomputed exactly from the gathered rows with
autograd. Same value and gradient as ``cdist(...).min()`` (up to exact ties), ~3× faster and far
lighter on memory (CPU_FEASIBILITY §3).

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
def nearest_index(
    x: torch.Tensor,
    y: torch.Tensor,
    y_valid: torch.Tensor | None = None,
    exclude_diagonal: bool = False,
    chunk_elems: int = CHUNK_ELEMS,
) -> torch.Tensor:
    """Index ``(B, P)`` of the nearest valid row of ``y`` ``(B, Q, D)`` for each row of ``x`` ``(B, P, D)``.

    ``exclude_diagonal`` forbids ``j == i`` (x and y indexed alike, the paper's ``j ≠ k``). Rows with
    no admissible neighbour get index 0; callers mask them out.
    """
    batch, p, _ = x.shape
    q = y.shape[1]
    dtype = torch.float64 if x.dtype == torch.float64 else torch.float32
    with torch.autocast(device_type=x.device.type, enabled=False):
        xf, yf = x.detach().to(dtype), y.detach().to(dtype)
        y2 = (yf * yf).sum(-1)  # (B, Q)
        if y_valid is not None:
            y2 = y2.masked_fill(~y_valid, float("inf"))
        out = torch.empty(batch, p, dtype=torch.long, device=x.device)
        step = max(1, chunk_elems // max(1, batch * q))
        for i0 in range(0, p, step):
            xc = xf[:, i0 : i0 + step]
            # |x|² is constant per row, so argmin of |y|² − 2 x·y is the nearest neighbour
            d = torch.baddbmm(y2[:, None, :], xc, yf.transpose(1, 2), alpha=-2.0)
            if exclude_diagonal:
                rows = torch.arange(i0, i0 + xc.shape[1], device=x.device)
                keep = rows < q
                d[:, keep.nonzero()[:, 0], rows[keep]] = float("inf")
            out[:, i0 : i0 + xc.shape[1]] = d.argmin(dim=-1)
    return out


def nearest_sq_dist(
    x: torch.Tensor,
    y: torch.Tensor,
    y_lengths: torch.Tensor | None = None,
    exclude_diagonal: bool = False,
) -> torch.Tensor:
    """``(B, P)`` squared distance from each row of ``x`` to its nearest valid row of ``y`` (with grad)."""
    y_valid = (
        None if y_lengths is None else length_mask(y_lengths, y.shape[1], y.shape[0], y.device)
    )
    idx = nearest_index(x, y, y_valid, exclude_diagonal)
    nearest = torch.gather(y, 1, idx[..., None].expand(-1, -1, y.shape[-1]))
    diff = x - nearest
    return (diff * diff).sum(-1)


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
    dx = nearest_sq_dist(x, y, ny if y_lengths is not None else None, exclude_diagonal)
    dy = nearest_sq_dist(y, x, nx if x_lengths is not None else None, exclude_diagonal)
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
