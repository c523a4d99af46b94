"""Train-mode BatchNorm (+ ReLU) of the shared MLPs: float32 kernels with a fused backward.

The shared MLPs normalise ``(rows, C)`` activations of 10–260 MB. PyTorch's CPU BatchNorm
accumulates in float64 and makes several passes over them; forward + backward of BatchNorm and
ReLU took about a third of a paper-configuration training step on the Skylake dev host
(docs/BENCHMARKS.md, training step). Here it is four passes over the rows, each a numba loop:

* forward: per-chunk mean and centred sum of squares (a chunk of rows stays in cache for its
  second pass), merged in float64 with Chan's formula, so no ``E[x²] − E[x]²`` cancellation
  (the float32 partial sums are over at most 32768 values, of deviations from a chunk centre);
  then ``y = max(a·x + b, 0)`` with ``a = γ/σ``, ``b = β − μ·a``;
* backward (the standard BatchNorm backward): ``Σ g`` and ``Σ g·(x − μ)`` over the rows where
  the output is positive (the ReLU mask is recomputed from ``x``, so nothing beyond the input is
  saved), then ``dx = a·g − a·Σg/n − a·σ⁻²·Σg(x − μ)·(x − μ)/n``.

Chunks are independent and merged in a fixed order, so the result does not depend on the thread
count. Parameters, buffers and running-stat updates are those of the ``nn.BatchNorm1d`` passed
in (momentum or cumulative average, unbiased variance for ``running_var``), so checkpoints and
eval mode are untouched. Anything else — eval mode with running stats, another dtype or device,
no affine parameters, a single row, tracing by ``torch.compile`` — goes through ``nn`` as before,
and so does everything when ``PAINTNET_BATCHNORM=nn`` is set (for A/B measurements).
"""

from __future__ import annotations

import os

import numba
import numpy as np
import torch
from torch import nn

from paintnet.model.ops import _run_parallel

BATCHNORM_ENV = "PAINTNET_BATCHNORM"
"""Set to ``nn`` to use ``nn.BatchNorm1d`` + ReLU everywhere (read at import)."""
FUSED = os.environ.get(BATCHNORM_ENV, "fused") != "nn"
"""Whether train-mode BatchNorm takes the fused path (tests toggle it)."""

_CHUNK_VALUES = 32768
"""Values per chunk of rows (128 KB of float32): the chunk is re-read from cache."""


def _chunk_rows(channels: int) -> int:
    return max(8, _CHUNK_VALUES // max(channels, 1))


@numba.njit(parallel=True, cache=True)
def _stats_kernel(x, rows, out):  # pragma: no cover - compiled
    """``out[k] = (c, Σ(x − c), Σ(x − c)²)`` of chunk ``k`` of ``rows`` rows, per column, about a
    centre ``c`` that is the chunk's float32 mean (taken relative to its first row, so that the
    float32 sums are of small numbers even for data far from zero)."""
    n, c = x.shape
    for k in numba.prange(out.shape[0]):
        lo = k * rows
        hi = min(n, lo + rows)
        s = np.zeros(c, np.float32)
        q = np.zeros(c, np.float32)
        centre = np.empty(c, np.float32)
        for i in range(lo, hi):
            for j in range(c):
                s[j] += x[i, j] - x[lo, j]
        inv = np.float32(1.0 / (hi - lo))
        for j in range(c):
            centre[j] = x[lo, j] + s[j] * inv
            s[j] = 0.0
        for i in range(lo, hi):
            for j in range(c):
                d = x[i, j] - centre[j]
                s[j] += d
                q[j] += d * d
        for j in range(c):
            out[k, 0, j] = centre[j]
            out[k, 1, j] = s[j]
            out[k, 2, j] = q[j]


@numba.njit(parallel=True, cache=True)
def _affine_kernel(x, a, b, relu, rows, y):  # pragma: no cover - compiled
    n, c = x.shape
    for k in numba.prange((n + rows - 1) // rows):
        for i in range(k * rows, min(n, (k + 1) * rows)):
            for j in range(c):
                v = x[i, j] * a[j] + b[j]
                if relu and v < 0:
                    v = np.float32(0.0)
                y[i, j] = v


@numba.njit(parallel=True, cache=True)
def _grad_stats_kernel(g, x, a, b, mu, relu, rows, out):  # pragma: no cover - compiled
    """``out[k] = (Σ g, Σ g·(x − μ))`` of chunk ``k``, with ``g`` zero where the ReLU was off."""
    n, c = x.shape
    for k in numba.prange(out.shape[0]):
        s = np.zeros(c, np.float32)
        q = np.zeros(c, np.float32)
        for i in range(k * rows, min(n, (k + 1) * rows)):
            for j in range(c):
                xv = x[i, j]
                gv = g[i, j]
                if relu and xv * a[j] + b[j] <= 0:
                    gv = np.float32(0.0)
                s[j] += gv
                q[j] += gv * (xv - mu[j])
        for j in range(c):
            out[k, 0, j] = s[j]
            out[k, 1, j] = q[j]


@numba.njit(parallel=True, cache=True)
def _grad_input_kernel(g, x, a, b, mu, ka, kb, kc, relu, rows, dx):  # pragma: no cover
    """``dx = ka·g + kb·(x − μ) + kc``, with ``g`` zero where the ReLU was off."""
    n, c = x.shape
    for k in numba.prange((n + rows - 1) // rows):
        for i in range(k * rows, min(n, (k + 1) * rows)):
            for j in range(c):
                xv = x[i, j]
                gv = g[i, j]
                if relu and xv * a[j] + b[j] <= 0:
                    gv = np.float32(0.0)
                dx[i, j] = ka[j] * gv + kb[j] * (xv - mu[j]) + kc[j]


@numba.njit(parallel=True, cache=True)
def _select_kernel(x, a, b, idx, sel, y):  # pragma: no cover - compiled
    """Per group ``g`` and column: the row of ``x[g]`` (``(G, K, C)``) where ``a·x + b`` is
    largest — the largest ``x`` where ``a ≥ 0``, the smallest where ``a < 0`` (first such row on
    ties) — its index, its ``x`` and ``a·x + b``."""
    groups, k_rows, c = x.shape
    for g in numba.prange(groups):
        hi = x[g, 0].copy()
        lo = x[g, 0].copy()
        hi_i = np.zeros(c, np.int64)
        lo_i = np.zeros(c, np.int64)
        for k in range(1, k_rows):
            for j in range(c):
                v = x[g, k, j]
                if v > hi[j]:
                    hi[j] = v
                    hi_i[j] = k
                if v < lo[j]:
                    lo[j] = v
                    lo_i[j] = k
        for j in range(c):
            if a[j] >= 0:
                idx[g, j] = hi_i[j]
                sel[g, j] = hi[j]
            else:
                idx[g, j] = lo_i[j]
                sel[g, j] = lo[j]
            y[g, j] = sel[g, j] * a[j] + b[j]


@numba.njit(parallel=True, cache=True)
def _pooled_grad_kernel(gy, x, idx, mu, ka, kb, kc, dx):  # pragma: no cover - compiled
    """``dx = kb·(x − μ) + kc`` everywhere, plus ``ka·gy`` at each group's selected row."""
    groups, k_rows, c = x.shape
    for g in numba.prange(groups):
        for k in range(k_rows):
            for j in range(c):
                dx[g, k, j] = kb[j] * (x[g, k, j] - mu[j]) + kc[j]
        for j in range(c):
            dx[g, idx[g, j], j] += ka[j] * gy[g, j]


def _chunk_counts(n: int, rows: int, chunks: int) -> np.ndarray:
    counts = np.full(chunks, float(rows))
    counts[-1] = n - rows * (chunks - 1)
    return counts


def batch_moments(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-column mean and biased variance of a float32 ``(n, C)`` array, in float64.

    Chunk ``k``: mean ``m_k = c_k + Σd/n_k`` and ``M2_k = Σd² − (Σd)²/n_k`` with ``d = x − c_k``
    (exact for any centre; ``Σd`` is tiny), merged with Chan's ``M2 = Σ M2_k + Σ n_k (m_k − μ)²``.
    """
    n, c = x.shape
    rows = _chunk_rows(c)
    chunks = (n + rows - 1) // rows
    part = np.empty((chunks, 3, c), np.float64)
    _run_parallel(_stats_kernel, x, rows, part)
    counts = _chunk_counts(n, rows, chunks)[:, None]
    means = part[:, 0] + part[:, 1] / counts
    mean = (means * counts).sum(0) / n
    m2 = (part[:, 2] - part[:, 1] ** 2 / counts).sum(0) + (counts * (means - mean) ** 2).sum(0)
    return mean, np.maximum(m2, 0.0) / n


def _normalisation(x: np.ndarray, weight: torch.Tensor, bias: torch.Tensor, eps: float):
    """Batch mean and variance (float64), ``1/σ``, ``γ`` (float64) and the float32 affine map
    ``a = γ/σ``, ``b = β − μ·a`` that BatchNorm applies to ``x`` ``(rows, C)``."""
    mean, var = batch_moments(x)
    rstd = 1.0 / np.sqrt(var + eps)
    w64 = weight.detach().double().numpy()
    a64 = w64 * rstd
    b = (bias.detach().double().numpy() - mean * a64).astype(np.float32)
    return mean, var, rstd, w64, a64.astype(np.float32), b


def _zero_grad(shift: tuple | None) -> torch.Tensor | None:
    """The gradient of a constant that train-mode BatchNorm cancels: exactly zero."""
    return None if shift is None else torch.zeros(shift[0], dtype=shift[1])


def _save(ctx, x, shift, consts: tuple, mean: np.ndarray, var: np.ndarray) -> tuple:
    """Keep what both backwards need; the batch moments leave as non-differentiable outputs."""
    ctx.save_for_backward(x)
    ctx.shift_shape = None if shift is None else (shift.shape, shift.dtype)
    ctx.consts = consts
    mean_t, var_t = torch.from_numpy(mean), torch.from_numpy(var)
    ctx.mark_non_differentiable(mean_t, var_t)
    return mean_t, var_t


def _input_grad_coefs(w64, rstd, sum_g, sum_gx, n: int):
    """BatchNorm's input gradient is ``ka·g + kb·(x − μ) + kc`` per column (before the ReLU
    mask or the max routing): the float64 coefficients, rounded once to float32."""
    a64 = w64 * rstd
    kb = (-a64 * rstd * rstd * sum_gx / n).astype(np.float32)
    kc = (-a64 * sum_g / n).astype(np.float32)
    return a64.astype(np.float32), kb, kc


class _BatchNormAct(torch.autograd.Function):
    """``(x, γ, β) → (act(BN(x)), batch mean, batch biased variance)``; the last two carry no
    gradient and feed the running-stat update."""

    @staticmethod
    def forward(ctx, x, weight, bias, shift, eps: float, relu: bool):
        xn = x.detach().numpy()
        mean, var, rstd, w64, a, b = _normalisation(xn, weight, bias, eps)
        y = torch.empty_like(x)
        _run_parallel(_affine_kernel, xn, a, b, relu, _chunk_rows(x.shape[1]), y.numpy())
        ctx.relu = relu
        return (y, *_save(ctx, x, shift, (a, b, mean, rstd, w64), mean, var))

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, gy, _gmean, _gvar):
        (x,) = ctx.saved_tensors
        a, b, mean, rstd, w64 = ctx.consts
        n, c = x.shape
        rows = _chunk_rows(c)
        xn = x.detach().numpy()
        g = gy.contiguous().numpy()
        mu = mean.astype(np.float32)
        chunks = (n + rows - 1) // rows
        part = np.empty((chunks, 2, c), np.float64)
        _run_parallel(_grad_stats_kernel, g, xn, a, b, mu, ctx.relu, rows, part)
        sum_g, sum_gx = part[:, 0].sum(0), part[:, 1].sum(0)
        dx = None
        if ctx.needs_input_grad[0]:
            ka, kb, kc = _input_grad_coefs(w64, rstd, sum_g, sum_gx, n)  # ka equals a
            dx = torch.empty_like(x)
            _run_parallel(
                _grad_input_kernel, g, xn, a, b, mu, ka, kb, kc, ctx.relu, rows, dx.numpy()
            )
        dw = torch.from_numpy((sum_gx * rstd).astype(np.float32))
        db = torch.from_numpy(sum_g.astype(np.float32))
        return dx, dw, db, _zero_grad(ctx.shift_shape), None, None


class _BatchNormMax(torch.autograd.Function):
    """``(x (G, K, C), γ, β) → (max over K of BN(x), batch mean, batch biased variance)``.

    BatchNorm is a per-column affine map, monotonic (also after float32 rounding), so its
    maximum is the map of the largest input where ``a = γ/σ ≥ 0`` and of the smallest where
    ``a < 0``: the normalised ``(G·K, C)`` tensor is never written. Backward: the gradient
    reaches one row per group and column, so ``Σ g`` and ``Σ g·(x − μ)`` are ``(G, C)``
    sums, and ``dx`` is one pass (the BatchNorm backward's dense terms plus the routed gradient).
    """

    @staticmethod
    def forward(ctx, x, weight, bias, shift, eps: float):
        groups, _, c = x.shape
        xn = x.detach().numpy()
        mean, var, rstd, w64, a, b = _normalisation(xn.reshape(-1, c), weight, bias, eps)
        idx = np.empty((groups, c), np.int64)
        sel = np.empty((groups, c), np.float32)
        y = torch.empty((groups, c), dtype=x.dtype)
        _run_parallel(_select_kernel, xn, a, b, idx, sel, y.numpy())
        return (y, *_save(ctx, x, shift, (idx, sel, mean, rstd, w64), mean, var))

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, gy, _gmean, _gvar):
        (x,) = ctx.saved_tensors
        idx, sel, mean, rstd, w64 = ctx.consts
        n = x.shape[0] * x.shape[1]
        g = gy.detach().contiguous().numpy()
        g64 = g.astype(np.float64)
        sum_g = g64.sum(0)
        sum_gx = (g64 * (sel - mean)).sum(0)
        dx = None
        if ctx.needs_input_grad[0]:
            ka, kb, kc = _input_grad_coefs(w64, rstd, sum_g, sum_gx, n)
            dx = torch.empty_like(x)
            mu = mean.astype(np.float32)
            _run_parallel(
                _pooled_grad_kernel, g, x.detach().numpy(), idx, mu, ka, kb, kc, dx.numpy()
            )
        dw = torch.from_numpy((sum_gx * rstd).astype(np.float32))
        db = torch.from_numpy(sum_g.astype(np.float32))
        return dx, dw, db, _zero_grad(ctx.shift_shape), None


def _fused_applies(x: torch.Tensor, bn: nn.BatchNorm1d) -> bool:
    if not FUSED or not (bn.training or bn.running_mean is None):
        return False  # eval with running stats: an affine map, nothing to fuse
    if torch.compiler.is_compiling() or not bn.affine:
        return False
    return (
        x.device.type == "cpu"
        and x.dtype == torch.float32
        and x.ndim == 2
        and x.shape[0] > 1
        and x.is_contiguous()
        and bn.weight is not None
        and bn.weight.dtype == torch.float32
    )


def fuses(x: torch.Tensor, bn: nn.BatchNorm1d) -> bool:
    """Whether ``Linear(x)`` followed by ``bn`` takes the fused path (``x`` the Linear's input),
    so the Linear can leave out its bias and pass it as ``shift``."""
    return _fused_applies(x, bn) and not torch.is_autocast_enabled(x.device.type)


@torch.no_grad()
def _update_running_stats(
    bn: nn.BatchNorm1d, mean: torch.Tensor, var: torch.Tensor, n: int, shift: torch.Tensor | None
):
    """What ``nn.BatchNorm1d`` does in train mode: momentum (or the cumulative average when it
    is None) and the unbiased variance for ``running_var``; ``shift`` is added to the mean."""
    if not (bn.training and bn.track_running_stats and bn.running_mean is not None):
        return
    if bn.num_batches_tracked is not None:
        bn.num_batches_tracked.add_(1)
    if bn.momentum is None:
        factor = 1.0 / float(bn.num_batches_tracked)  # type: ignore[arg-type]
    else:
        factor = bn.momentum
    if shift is not None:
        mean = mean + shift.detach().double()
    rm, rv = bn.running_mean, bn.running_var
    assert rm is not None and rv is not None
    rm.mul_(1.0 - factor).add_(mean.to(rm.dtype), alpha=factor)
    rv.mul_(1.0 - factor).add_((var * (n / (n - 1))).to(rv.dtype), alpha=factor)


def batch_norm_act(
    x: torch.Tensor, bn: nn.BatchNorm1d, relu: bool, shift: torch.Tensor | None = None
) -> torch.Tensor:
    """``relu(bn(x + shift))`` (or without the ReLU) for 2-D ``x``, with ``bn``'s parameters
    and buffers.

    In train mode on float32 CPU rows this is the fused path above; otherwise exactly ``bn``
    followed by an in-place ReLU. ``shift``: a per-column constant left out of ``x`` (a Linear's
    bias; train-mode BatchNorm cancels it), used for the running mean; its gradient is zero.
    """
    if not _fused_applies(x, bn):
        y = bn(x if shift is None else x + shift)
        return torch.relu_(y) if relu else y
    y, mean, var = _BatchNormAct.apply(x, bn.weight, bn.bias, shift, bn.eps, relu)
    _update_running_stats(bn, mean, var, x.shape[0], shift)
    return y


def batch_norm_max(
    z: torch.Tensor, bn: nn.BatchNorm1d, shift: torch.Tensor | None = None
) -> torch.Tensor | None:
    """``max`` over the middle axis of ``bn`` applied to ``z + shift`` ``(G, K, C)`` (as rows
    ``(G·K, C)``), i.e. a shared MLP's last BatchNorm followed by its max-pool, or None where
    the fused path does not apply (the caller then runs ``bn`` and the pool itself, on
    ``z + shift``). ``shift`` as in :func:`batch_norm_act`."""
    if z.ndim != 3 or not z.is_contiguous() or not _fused_applies(z.view(-1, z.shape[-1]), bn):
        return None
    y, mean, var = _BatchNormMax.apply(z, bn.weight, bn.bias, shift, bn.eps)
    _update_running_stats(bn, mean, var, z.shape[0] * z.shape[1], shift)
    return y
