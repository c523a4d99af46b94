"""Checkpoints that load anywhere: a dict of tensors and plain Python values, config as JSON.

A checkpoint holds the model, optimiser and scheduler states, the RNG states of Python, NumPy
and torch (CPU and CUDA; :func:`paintnet.runtime.rng_state`), the epoch/step counters and the
run's full config as a JSON string.
Nothing is pickled as a class, so ``torch.load(..., weights_only=True, map_location="cpu")``
reads it on any machine, with or without a GPU. Writes are atomic (temp file + rename), so a
run killed mid-save keeps its previous checkpoint.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import torch

from paintnet.errors import InputError
from paintnet.io.atomic import atomic_open
from paintnet.runtime import rng_state

FORMAT = "paintnet-checkpoint-v1"
LAST = "last.pt"
BEST = "best.pt"


def _to_cpu(obj: Any) -> Any:
    if isinstance(obj, torch.Tensor):
        return obj.detach().cpu()
    if isinstance(obj, dict):
        return {k: _to_cpu(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return type(obj)(_to_cpu(v) for v in obj)
    return obj


def save_checkpoint(
    path: str | Path,
    *,
    model: dict[str, torch.Tensor],
    config: dict[str, Any],
    epoch: int,
    step: int,
    optimizer: dict[str, Any] | None = None,
    scheduler: dict[str, Any] | None = None,
    extra: dict[str, Any] | None = None,
    with_rng: bool = True,
) -> None:
    """Write a checkpoint atomically; ``model`` etc. are ``state_dict()`` results."""
    payload: dict[str, Any] = {
        "format": FORMAT,
        "config_json": json.dumps(config, sort_keys=True),
        "epoch": int(epoch),
        "step": int(step),
        "model": _to_cpu(model),
        "optimizer": _to_cpu(optimizer) if optimizer is not None else None,
        "scheduler": scheduler,
        "extra": _to_cpu(extra or {}),
    }
    if with_rng:
        payload["rng"] = rng_state()
    with atomic_open(path, "wb") as f:
        torch.save(payload, f)


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """Read a checkpoint on CPU with ``weights_only=True``; ``config`` is the parsed JSON."""
    path = Path(path)
    if path.is_dir():
        path = path / BEST if (path / BEST).is_file() else path / LAST
    if not path.is_file():
        raise InputError("checkpoint not found", path)
    try:
        ck = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # a truncated or foreign file
        raise InputError(f"cannot read checkpoint ({type(e).__name__}: {e})", path) from None
    if not isinstance(ck, dict) or ck.get("format") != FORMAT:
        raise InputError(f"not a paintnet checkpoint (expected format {FORMAT})", path)
    ck["config"] = json.loads(ck["config_json"])
    ck["path"] = str(path)
    return ck
