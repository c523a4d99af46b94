"""Training augmentation that keeps expert programs valid: one rigid motion (or scaling) per
sample, applied to its cloud, poses and segments together.

* **Rotation about the vertical axis.** Every generator builds parts z-up (the bottom of a
  cuboid, a bin's floor, a shelf's base lie on z = const), so only rotations about z keep
  "up" meaningful; normalised space is centred on the part, so the axis runs through it.
  Positions and spray directions turn together: a deposit point stays on the turned surface
  and its direction keeps facing it.
* **Mirroring** (x → −x) flips handedness: a counter-clockwise loop becomes clockwise. To keep
  the expert's handedness, every segment's poses are reversed, so the mirrored program runs
  its strokes the other way round (the set of segments is unordered for the loss, so only the
  order inside a segment matters). Directions are mirrored with the points, so they still face
  the mirrored surface.
* **Scale jitter** multiplies positions by one factor per sample (directions are unit vectors
  and stay as they are).

The point cloud's PointNet++ neighbourhoods are computed once per sample
(:mod:`paintnet.model.samples`) and reused: farthest-point sampling and ball queries depend
only on distances, so they are exactly those of the moved cloud for rotations and mirrors; under
a scale jitter they are the unscaled cloud's (as if the ball radius scaled with the part).

Draws come from a generator seeded by ``(seed, step)``, so a resumed run augments the same way.
"""

from __future__ import annotations

import math
from typing import Any

import torch

POS = slice(0, 3)
DIR = slice(3, 6)


def _transforms(
    n: int, rotate_deg: float, mirror: bool, scale: float, gen: torch.Generator
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Per sample: a 3x3 orthogonal matrix (rotation about z, then mirror), a position scale
    factor and whether it is mirrored."""
    ang = (torch.rand(n, generator=gen, dtype=torch.float64) * 2 - 1) * math.radians(rotate_deg)
    c, s = torch.cos(ang), torch.sin(ang)
    m = torch.zeros(n, 3, 3, dtype=torch.float64)
    m[:, 0, 0], m[:, 0, 1], m[:, 1, 0], m[:, 1, 1], m[:, 2, 2] = c, -s, s, c, 1.0
    flip = torch.rand(n, generator=gen) < 0.5 if mirror else torch.zeros(n, dtype=torch.bool)
    m[flip, 0, :] *= -1.0
    k = 1.0 + (torch.rand(n, generator=gen, dtype=torch.float64) * 2 - 1) * scale
    return m, k, flip


def _apply(x: torch.Tensor, m: torch.Tensor, k: torch.Tensor, has_dir: bool) -> torch.Tensor:
    """``x`` ``(B, ..., 3 or 6)``: positions (and directions) by the per-sample ``m``, ``k``."""
    shape = x.shape
    flat = x.reshape(shape[0], -1, shape[-1])
    mm = m.to(x.dtype)
    out = flat.clone()
    out[..., POS] = torch.einsum("bij,bnj->bni", mm, flat[..., POS]) * k.to(x.dtype)[:, None, None]
    if has_dir:
        out[..., DIR] = torch.einsum("bij,bnj->bni", mm, flat[..., DIR])
    return out.reshape(shape)


def augment_batch(
    batch: dict[str, Any],
    *,
    rotate_deg: float = 0.0,
    mirror: bool = False,
    scale: float = 0.0,
    seed: int = 0,
    step: int = 0,
) -> dict[str, Any]:
    """A copy of a training batch with each sample moved (see the module docstring);
    ``points``, ``poses``, ``segments`` (and the multi-path ``fixed_strokes``) change together,
    padding stays zero. The identity when every option is off."""
    if rotate_deg <= 0 and not mirror and scale <= 0:
        return batch
    gen = torch.Generator().manual_seed(int(seed) * 1_000_003 + int(step))
    n = batch["points"].shape[0]
    m, k, flip = _transforms(n, rotate_deg, mirror, scale, gen)
    dev = batch["points"].device
    m, k, flip = m.to(dev), k.to(dev), flip.to(dev)
    out = dict(batch)
    out["points"] = _apply(batch["points"], m, k, has_dir=False)
    out["poses"] = _apply(batch["poses"], m, k, has_dir=True)
    segs = _apply(batch["segments"], m, k, has_dir=True)
    if segs.ndim == 4 and bool(flip.any()):
        segs = torch.where(flip[:, None, None, None], segs.flip(2), segs)
    out["segments"] = segs
    if "fixed_strokes" in batch:  # (B, S, P, 6): reversed along the stroke when mirrored
        fs = _apply(batch["fixed_strokes"], m, k, has_dir=True)
        out["fixed_strokes"] = torch.where(flip[:, None, None, None], fs.flip(2), fs)
    return out
