"""Optional encoder initialisation from a user-supplied ModelNet40 PointNet++ SSG checkpoint.

The public file (``pointnet2_ssg_wo_normals/checkpoints/best_model.pth``, [Pointnet2-pytorch]
in docs/REFERENCES.md) is
a dict ``{epoch, instance_acc, class_acc, model_state_dict, optimizer_state_dict}`` whose
accuracies are numpy scalars. It is read with ``torch.load(weights_only=True)`` and only the numpy
scalar/dtype reconstructors allow-listed — never with arbitrary unpickling. Its
``sa{1,2,3}.mlp_convs.{i}`` 1×1 ``Conv2d`` weights ``(out, in, 1, 1)`` map onto our
``Linear`` weights ``(out, in)`` and ``sa{1,2,3}.mlp_bns.{i}`` onto our BatchNorm1d layers; the
classifier (``fc*``, ``bn1/2``) is ignored.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from paintnet.errors import InputError

log = logging.getLogger(__name__)

_BN_KEYS = ("weight", "bias", "running_mean", "running_var", "num_batches_tracked")


def _numpy_safe_globals() -> list[Any]:
    """Reconstructors a numpy-1.x or numpy-2 pickle of numpy scalars refers to."""
    scalar = np._core.multiarray.scalar  # type: ignore[attr-defined]  # numpy >= 2
    safe: list[Any] = [
        scalar,
        (scalar, "numpy.core.multiarray.scalar"),  # name in files pickled by numpy 1.x
        np.dtype,
    ]
    safe += [getattr(np.dtypes, n) for n in dir(np.dtypes) if n.endswith("DType")]
    return safe


def read_checkpoint(path: str | Path) -> dict[str, torch.Tensor]:
    """The state dict of a ModelNet checkpoint (``model_state_dict`` or a plain state dict)."""
    path = Path(path)
    if not path.is_file():
        raise InputError("ModelNet checkpoint not found", path=path)
    try:
        with torch.serialization.safe_globals(_numpy_safe_globals()):
            obj = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # unpickling errors come in many types
        raise InputError(
            f"cannot read checkpoint safely: {type(exc).__name__}: {exc}", path
        ) from None
    state = obj.get("model_state_dict", obj) if isinstance(obj, dict) else None
    if not isinstance(state, dict):
        raise InputError("checkpoint holds no state dict ('model_state_dict')", path=path)
    return {k.removeprefix("module."): v for k, v in state.items() if isinstance(v, torch.Tensor)}


def map_modelnet_state(
    state: dict[str, torch.Tensor], encoder: nn.Module
) -> dict[str, torch.Tensor]:
    """Rename/reshape ``sa*.mlp_convs/mlp_bns`` tensors to ``encoder``'s parameter names.

    Raises :class:`InputError` when a layer is missing or its shape does not match (e.g. an
    encoder preset other than ``paper``).
    """
    own = encoder.state_dict()
    out: dict[str, torch.Tensor] = {}
    problems: list[str] = []
    for name in own:
        parts = name.split(".")  # sa{l}.mlp.layers.{i}.{linear|bn}.{key}
        if len(parts) != 6 or parts[1:3] != ["mlp", "layers"]:
            continue
        sa, i, kind, key = parts[0], parts[3], parts[4], parts[5]
        src = f"{sa}.mlp_convs.{i}.{key}" if kind == "linear" else f"{sa}.mlp_bns.{i}.{key}"
        if src not in state:
            problems.append(f"missing {src}")
            continue
        t = state[src]
        if kind == "linear" and key == "weight" and t.ndim == 4:
            t = t[:, :, 0, 0]
        if tuple(t.shape) != tuple(own[name].shape):
            problems.append(f"{src} has shape {tuple(t.shape)}, need {tuple(own[name].shape)}")
            continue
        out[name] = t.to(own[name].dtype)
    if problems:
        raise InputError(
            "ModelNet checkpoint does not fit this encoder (use the 'paper' encoder preset): "
            + "; ".join(problems[:5])
            + (f" and {len(problems) - 5} more" if len(problems) > 5 else "")
        )
    return out


def load_modelnet_encoder(model: nn.Module, path: str | Path) -> list[str]:
    """Initialise ``model.encoder`` from the checkpoint at ``path``; returns the loaded names."""
    encoder: nn.Module = model.encoder if hasattr(model, "encoder") else model  # type: ignore[assignment]
    mapped = map_modelnet_state(read_checkpoint(path), encoder)
    missing, unexpected = encoder.load_state_dict(mapped, strict=False)
    if unexpected:  # cannot happen: names come from the encoder itself
        raise RuntimeError(f"unexpected keys {unexpected}")
    log.info("loaded %d encoder tensors from %s (%d left at init)", len(mapped), path, len(missing))
    return sorted(mapped)
