"""PointNet++ SSG encoder (no normals), channels-last.

The original applies ``Conv2d(1×1) → BatchNorm2d → ReLU`` to a ``(B, C, ns, S)`` tensor. A 1×1
convolution is a ``Linear`` over channels and BatchNorm2d normalises per channel over all other
axes, so ``Linear → BatchNorm1d → ReLU`` on the flattened ``(B·S·ns, C)`` rows is the same function
with the same parameters (the ModelNet weights map 1:1, see :mod:`paintnet.model.pretrained`) —
and on a CPU it runs faster, most of all under bf16 autocast (docs/BENCHMARKS.md).

Grouping follows the reference: relative xyz of the neighbours, *then* their features, max-pooled
over the neighbourhood; the group-all level takes absolute xyz then features.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from paintnet.model.batchnorm import batch_norm_act, batch_norm_max, fuses
from paintnet.model.config import EncoderConfig
from paintnet.model.groups import SAGroups, compute_groups


class LinearBNReLU(nn.Module):
    """``Linear → BatchNorm1d → ReLU`` on 2-D ``(rows, C)`` input.

    In train mode the BatchNorm (+ ReLU) is the fused float32 one of
    :mod:`paintnet.model.batchnorm` (same ``nn.BatchNorm1d`` parameters and buffers), and the
    Linear's bias, which train-mode BatchNorm cancels, only enters the running mean (its
    gradient is exactly zero, as in the unfused layer up to rounding). In eval mode
    the BatchNorm is an affine map and is folded into the Linear on the fly
    (``W' = W·γ/σ``, ``b' = (b − μ)·γ/σ + β``), saving a pass over the activations at inference.
    """

    def __init__(self, c_in: int, c_out: int):
        super().__init__()
        self.linear = nn.Linear(c_in, c_out)
        self.bn = nn.BatchNorm1d(c_out)

    def _folds(self) -> bool:
        bn = self.bn
        return not self.training and bn.running_mean is not None and bn.running_var is not None

    def normalize(self, z: torch.Tensor, relu: bool) -> torch.Tensor:
        """``BN(z)`` of an already applied Linear, then ReLU if ``relu``."""
        return batch_norm_act(z, self.bn, relu)

    def pre_activation(self, x: torch.Tensor, relu: bool = False) -> torch.Tensor:
        """``BN(Linear(x))``, with the ReLU if ``relu``."""
        bn = self.bn
        if not self._folds():
            if fuses(x, bn):  # train-mode BN cancels the Linear's bias: one pass fewer
                return batch_norm_act(F.linear(x, self.linear.weight), bn, relu, self.linear.bias)
            return batch_norm_act(self.linear(x), bn, relu)
        assert bn.running_mean is not None and bn.running_var is not None
        scale = bn.running_var.add(bn.eps).rsqrt()
        if bn.weight is not None:
            scale = scale * bn.weight
        bias = (self.linear.bias - bn.running_mean) * scale
        if bn.bias is not None:
            bias = bias + bn.bias
        z = F.linear(x, self.linear.weight * scale[:, None], bias)
        return torch.relu_(z) if relu else z

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.pre_activation(x, relu=True)

    def max_pool(
        self, x: torch.Tensor, lead: torch.Size, dim: int, linear_applied: bool = False
    ) -> torch.Tensor:
        """Max over axis ``dim`` of ``lead`` of ``BN(Linear(x))`` (no ReLU), ``x`` being
        ``(prod(lead), C_in)`` rows, or already ``Linear(x)`` with ``linear_applied``.

        In train mode, pooling over the last axis of ``lead`` (every SA level) goes through
        :func:`paintnet.model.batchnorm.batch_norm_max`, which never writes the normalised rows.
        """
        if dim == len(lead) - 1 and not self._folds():
            shift = None
            if linear_applied:
                z = x
            elif fuses(x, self.bn):  # as in pre_activation
                z, shift = F.linear(x, self.linear.weight), self.linear.bias
            else:
                z = self.linear(x)
            pooled = batch_norm_max(z.view(-1, lead[-1], z.shape[-1]), self.bn, shift)
            if pooled is not None:
                return pooled.view(*lead[:-1], z.shape[-1])
            z = batch_norm_act(z, self.bn, False, shift)
        elif linear_applied:
            z = self.normalize(x, relu=False)
        else:
            z = self.pre_activation(x)
        return _max_pool(z.reshape(*lead, z.shape[-1]), dim)


class SharedMLP(nn.Module):
    """Point-wise MLP over the last axis of a tensor of any shape, optionally max-pooled."""

    def __init__(self, c_in: int, widths: tuple[int, ...]):
        super().__init__()
        dims = (c_in, *widths)
        self.layers = nn.ModuleList(LinearBNReLU(a, b) for a, b in zip(dims, dims[1:]))

    def forward(
        self, x: torch.Tensor, pool_dim: int | None = None, first_applied: bool = False
    ) -> torch.Tensor:
        """Apply the layers to ``x`` ``(*lead, C)``; with ``pool_dim`` (an axis of ``lead``),
        return the max over it.

        ``first_applied``: ``x`` already holds the first layer's *linear* output (see
        :class:`SetAbstraction`). Pooling happens before the last ReLU — ``relu`` is monotonic,
        so ``max ∘ relu = relu ∘ max`` — which saves one pass over the largest tensor.
        """
        lead = x.shape[:-1]
        y = x.reshape(-1, x.shape[-1])
        last = len(self.layers) - 1
        layer: LinearBNReLU
        for i, layer in enumerate(self.layers):  # type: ignore[assignment]
            linear_applied = i == 0 and first_applied
            if i == last and pool_dim is not None:
                return torch.relu_(layer.max_pool(y, lead, pool_dim, linear_applied))
            if linear_applied:
                y = layer.normalize(y, relu=True)
            else:
                y = layer.pre_activation(y, relu=True)
        return y.reshape(*lead, y.shape[-1])


def _max_pool(x: torch.Tensor, dim: int) -> torch.Tensor:
    """Max over ``dim``: ``amax`` (4–8× faster forward) without autograd, ``max`` with indices
    (a single-scatter backward, 2–3× cheaper than ``amax``'s) when a gradient is needed."""
    if torch.is_grad_enabled() and x.requires_grad:
        return x.max(dim=dim).values
    return x.amax(dim=dim)


def _gather_rows(x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """``x`` ``(B, N, C)``, ``idx`` ``(B, *I)`` → ``(B, *I, C)`` via one flat ``index_select``.

    ``index_select``'s backward is a single ``index_add``, cheaper on CPU than advanced indexing.
    """
    b, n, c = x.shape
    offset = (torch.arange(b, device=idx.device) * n).view(b, *([1] * (idx.ndim - 1)))
    flat = (idx + offset).reshape(-1)
    return x.reshape(b * n, c).index_select(0, flat).view(*idx.shape, c)


class SetAbstraction(nn.Module):
    """One sampled level: gather neighbourhoods, shared MLP, max over neighbours.

    With input features, the first layer's feature part is applied *before* grouping:
    ``W·[p_j − c, f_j] + b = W_f·f_j + (W_xyz·(p_j − c) + b)``, so the big ``C_f → C_1`` matmul
    runs once per input point instead of once per (centre, neighbour) pair (16× fewer rows at
    SA2); only the 3-wide relative-xyz part runs per pair. Same parameters, same function (the
    relative xyz stay exact, so bf16 autocast loses no more precision than the plain layout).
    """

    def __init__(self, c_in: int, widths: tuple[int, ...]):
        super().__init__()
        self.c_in = c_in
        self.mlp = SharedMLP(c_in + 3, widths)

    def forward(
        self,
        xyz: torch.Tensor,
        feats: torch.Tensor | None,
        centers: torch.Tensor,
        neighbors: torch.Tensor,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        new_xyz = _gather_rows(xyz, centers)  # (B, S, 3)
        if feats is None:
            rel = _gather_rows(xyz, neighbors) - new_xyz.unsqueeze(2)  # (B, S, ns, 3)
            return new_xyz, self.mlp(rel, pool_dim=2)
        first: nn.Linear = self.mlp.layers[0].linear  # type: ignore[assignment]
        rel = _gather_rows(xyz, neighbors) - new_xyz.unsqueeze(2)  # (B, S, ns, 3), exact
        per_point = F.linear(feats, first.weight[:, 3:])  # (B, N, C1): W_f·f_j once per point
        pre = _gather_rows(per_point, neighbors) + F.linear(rel, first.weight[:, :3], first.bias)
        return new_xyz, self.mlp(pre, pool_dim=2, first_applied=True)


class GroupAll(nn.Module):
    """Final level: every point is one neighbourhood; absolute xyz then features."""

    def __init__(self, c_in: int, widths: tuple[int, ...]):
        super().__init__()
        self.mlp = SharedMLP(c_in + 3, widths)

    def forward(self, xyz: torch.Tensor, feats: torch.Tensor | None) -> torch.Tensor:
        grouped = xyz if feats is None else torch.cat([xyz, feats], -1)
        return self.mlp(grouped, pool_dim=1)


class PointNet2Encoder(nn.Module):
    """Cloud ``(B, N, 3)`` → global feature ``(B, encoder.out_dim)``.

    Submodules are named ``sa1, sa2, …`` like the reference (the last one is the group-all level).
    """

    def __init__(self, encoder: EncoderConfig, ops_backend: str = "auto", fps_start: int = 0):
        super().__init__()
        self.config = encoder
        self.ops_backend = ops_backend
        self.fps_start = fps_start
        c = 0
        for i, lv in enumerate(encoder.levels):
            self.add_module(f"sa{i + 1}", SetAbstraction(c, lv.mlp))
            c = lv.mlp[-1]
        self.add_module(f"sa{len(encoder.levels) + 1}", GroupAll(c, encoder.global_mlp))

    def groups(self, points: torch.Tensor) -> SAGroups:
        """Neighbourhoods of ``points`` with this encoder's backend (no gradient)."""
        return compute_groups(points.detach(), self.config, self.ops_backend, self.fps_start)

    def forward(self, points: torch.Tensor, groups: SAGroups | None = None) -> torch.Tensor:
        if points.ndim != 3 or points.shape[-1] != 3:
            raise ValueError(f"points must be (B, N, 3), got {tuple(points.shape)}")
        if groups is None:
            groups = self.groups(points)
        else:
            if not groups.batched:  # one sample's groups with a batch of one cloud
                groups = SAGroups.stack([groups])
            groups.check(self.config, points.shape[0])
        groups = groups.to_torch(points.device)
        xyz, feats = points, None
        for i in range(len(self.config.levels)):
            sa = getattr(self, f"sa{i + 1}")
            xyz, feats = sa(xyz, feats, groups.centers[i], groups.neighbors[i])
        return getattr(self, f"sa{len(self.config.levels) + 1}")(xyz, feats)
