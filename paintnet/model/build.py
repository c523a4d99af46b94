"""Entry points of the model package: configs, :func:`build_model`, neighbourhood caching.

Everything the trainer and the predictor need is importable from here::

    from paintnet.model.build import ModelConfig, build_model, compute_groups, SAGroups
"""

from __future__ import annotations

import torch

from paintnet.model.config import ENCODER_PRESETS, EncoderConfig, ModelConfig, SALevel
from paintnet.model.groups import SAGroups, compute_groups
from paintnet.model.planner import PaintNetPlanner
from paintnet.model.pretrained import load_modelnet_encoder

__all__ = [
    "ENCODER_PRESETS",
    "EncoderConfig",
    "ModelConfig",
    "PaintNetPlanner",
    "SAGroups",
    "SALevel",
    "build_model",
    "compile_model",
    "compute_groups",
    "load_modelnet_encoder",
]


def build_model(cfg: ModelConfig, seed: int | None = None) -> PaintNetPlanner:
    """The planner for ``cfg``; with ``seed``, its initial weights depend on nothing else.

    The seed is applied inside a forked RNG, so the caller's global torch RNG is untouched.
    """
    cls = PaintNetPlanner
    if cfg.kind == "masks":
        from paintnet.model.masks import PathMaskPlanner

        cls = PathMaskPlanner
    if seed is None:
        return cls(cfg)
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        return cls(cfg)


def compile_model(model: PaintNetPlanner, **compile_kwargs) -> PaintNetPlanner:
    """``torch.compile`` the dense parts in place (SA MLPs and head), never FPS / ball query.

    Compiling the FPS loop is slow to build and runs slower (docs/BENCHMARKS.md), so only the
    modules after the neighbourhood search are compiled; the model's ``forward`` stays eager and
    calls them. The first step pays the compile (tens of seconds on 2 CPU cores); changing the
    batch size recompiles, so use ``drop_last`` batches. Returns the same model object.
    """
    compile_kwargs.setdefault("dynamic", False)
    encoder = model.encoder
    for i in range(len(encoder.config.levels) + 1):
        getattr(encoder, f"sa{i + 1}").compile(**compile_kwargs)
    model.head.compile(**compile_kwargs)
    return model
