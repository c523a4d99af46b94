"""The checkpoint file: a dict of tensors and plain Python values, config as JSON, versioned.

A checkpoint holds the model weights (with their SHA-256, so damaged weights are caught), the
optimiser and scheduler states, the RNG states of Python, NumPy and torch (CPU and CUDA;
:func:`paintnet.runtime.rng_state`), the epoch/step counters and the run's full config as a JSON
string. Nothing is pickled as a class, so ``torch.load(..., weights_only=True,
map_location="cpu")`` reads it on any machine, with or without a GPU. Writes are atomic (temp file
+ rename), so a run killed mid-save keeps its previous checkpoint.

Versions: ``format`` is ``paintnet-checkpoint-v<N>`` and ``format_version`` is N. Files written
before ``format_version`` existed carry only the ``format`` string (version 1, read as such), and
readers that predate it check only that string, so a version-1 file is still one string to them.
Every way a file can be wrong is an :class:`~paintnet.errors.InputError` naming it, in one line.
"""

from __future__ import annotations

import hashlib
import json
import pickle
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch

from paintnet.errors import InputError
from paintnet.io.atomic import atomic_open
from paintnet.runtime import rng_state

FORMAT_VERSION = 1
"""The version this paintnet writes; it reads :data:`OLDEST_FORMAT_VERSION` up to this one."""
OLDEST_FORMAT_VERSION = 1
FORMAT = f"paintnet-checkpoint-v{FORMAT_VERSION}"
LAST = "last.pt"
BEST = "best.pt"
_FORMAT_RE = re.compile(r"paintnet-checkpoint-v(\d+)")
_ZIP_MAGIC = b"PK\x03\x04"  # torch.save writes a zip archive


def _to_cpu(obj: Any) -> Any:
    if isinstance(obj, torch.Tensor):
        return obj.detach().cpu()
    if isinstance(obj, dict):
        return {k: _to_cpu(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return type(obj)(_to_cpu(v) for v in obj)
    return obj


def weights_digest(state: Mapping[str, torch.Tensor]) -> str:
    """SHA-256 of a state dict's names, dtypes, shapes and bytes (the zip reader checks none)."""
    h = hashlib.sha256()
    for name in sorted(state):
        t = state[name].detach().cpu().contiguous()
        h.update(f"{name}:{t.dtype}:{tuple(t.shape)};".encode())
        h.update(t.reshape(-1).view(torch.uint8).numpy().data)
    return h.hexdigest()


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
    weights = _to_cpu(model)
    payload: dict[str, Any] = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "config_json": json.dumps(config, sort_keys=True),
        "epoch": int(epoch),
        "step": int(step),
        "model": weights,
        "model_sha256": weights_digest(weights),
        "optimizer": _to_cpu(optimizer) if optimizer is not None else None,
        "scheduler": scheduler,
        "extra": _to_cpu(extra or {}),
    }
    if with_rng:
        payload["rng"] = rng_state()
    with atomic_open(path, "wb") as f:
        torch.save(payload, f)


def checkpoint_file(path: str | Path) -> Path:
    """The file a run folder loads from (``best.pt``, else ``last.pt``), or ``path`` itself."""
    path = Path(path)
    if not path.is_dir():
        return path
    for name in (BEST, LAST):
        if (path / name).is_file():
            return path / name
    raise InputError(f"run folder holds no {BEST} or {LAST} (not a paintnet run?)", path)


def _torch_load(path: Path) -> Any:
    """``torch.load`` with its many failures (paragraph-long messages) said in one line."""
    if not path.is_file():
        raise InputError("checkpoint not found", path)
    with open(path, "rb") as f:
        head = f.read(4)
    if not head:
        raise InputError("empty file, not a paintnet checkpoint", path)
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError:
        if head != _ZIP_MAGIC:
            raise InputError("not a paintnet checkpoint (not a torch file)", path) from None
        raise InputError(
            "not a paintnet checkpoint (it holds pickled objects, not only tensors and values)",
            path,
        ) from None
    except Exception as e:  # truncated archives, damaged records, foreign bytes
        if head != _ZIP_MAGIC:
            raise InputError("not a paintnet checkpoint (not a torch file)", path) from None
        first = str(e).split(".")[0][:120]
        raise InputError(
            f"truncated or corrupt checkpoint ({type(e).__name__}: {first})", path
        ) from None


def _readable() -> str:
    if OLDEST_FORMAT_VERSION == FORMAT_VERSION:
        return f"version {FORMAT_VERSION}"
    return f"versions {OLDEST_FORMAT_VERSION} to {FORMAT_VERSION}"


def _format_version(ck: dict[str, Any], path: Path) -> int:
    fmt = ck.get("format")
    match = _FORMAT_RE.fullmatch(fmt) if isinstance(fmt, str) else None
    if match is None:
        raise InputError(f"not a paintnet checkpoint (no '{FORMAT}' format mark)", path)
    version = ck.get("format_version", int(match.group(1)))
    if not isinstance(version, int) or version != int(match.group(1)):
        raise InputError(f"corrupt checkpoint (format {fmt!r}, format_version {version!r})", path)
    if version > FORMAT_VERSION:
        raise InputError(
            f"checkpoint format version {version} is newer than this paintnet reads "
            f"({_readable()}): upgrade paintnet",
            path,
        )
    if version < OLDEST_FORMAT_VERSION:
        raise InputError(
            f"checkpoint format version {version} is older than this paintnet reads "
            f"({_readable()})",
            path,
        )
    return version


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """Read a checkpoint file (or a run folder's, :func:`checkpoint_file`) on CPU.

    The dict as saved, plus ``config`` (the parsed JSON), ``path`` and ``format_version``.
    Raises :class:`InputError` naming the file when it is missing, not a paintnet checkpoint,
    truncated or corrupt (weights included), or of a format version this paintnet cannot read.
    """
    path = checkpoint_file(path)
    ck = _torch_load(path)
    if not isinstance(ck, dict):
        raise InputError(f"not a paintnet checkpoint (holds a {type(ck).__name__})", path)
    version = _format_version(ck, path)
    weights = ck.get("model")
    if not isinstance(weights, dict) or not all(
        isinstance(t, torch.Tensor) for t in weights.values()
    ):
        raise InputError("corrupt checkpoint: it holds no model weights", path)
    if not isinstance(ck.get("epoch"), int) or not isinstance(ck.get("step"), int):
        raise InputError("corrupt checkpoint: its epoch and step counters are missing", path)
    digest = ck.get("model_sha256")  # absent in files written before it was recorded
    if digest is not None and digest != weights_digest(weights):
        raise InputError("corrupt checkpoint: its weights do not match their checksum", path)
    try:
        config = json.loads(ck["config_json"])
    except (KeyError, TypeError, ValueError):
        raise InputError("corrupt checkpoint: its config is missing or not JSON", path) from None
    if not isinstance(config, dict):
        raise InputError("corrupt checkpoint: its config is not a JSON object", path)
    ck.update(config=config, path=str(path), format_version=version)
    return ck
