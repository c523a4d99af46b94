"""The trained models that come with paintnet: a registry, a SHA-256 check, the half-precision file.

A shipped model is a weights-only checkpoint (:mod:`paintnet.model.checkpoint`, no optimiser or
RNG state) with its floating tensors stored at half precision, in ``paintnet/model/weights/``
beside ``models.json``, the registry: each model's file, the file's SHA-256 and size, what it was
trained on and its measured figures (the card is docs/MODELS.md). ``default`` names the model
``paintnet plan`` sketches with when it is given neither ``--checkpoint``, ``--sketch`` nor
``--no-sketch``.

The whole file's SHA-256 is checked before it is read, so a file damaged on disk or by a
partial download is refused in one line saying how to restore it, never a traceback.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch

from paintnet.errors import InputError
from paintnet.model.checkpoint import load_checkpoint, save_checkpoint

WEIGHTS_DIR = Path(__file__).resolve().parent / "weights"
REGISTRY = WEIGHTS_DIR / "models.json"
DEFAULT = "default"
"""The name that stands for the registry's default model."""
RESTORE = "restore it with `git checkout -- paintnet/model/weights` or reinstall paintnet"


@dataclass(frozen=True)
class ShippedModel:
    """One entry of the registry (``models.json``)."""

    name: str
    file: Path
    sha256: str
    size_bytes: int
    summary: str = ""
    categories: tuple[str, ...] = ()
    trained: dict[str, Any] = field(default_factory=dict)
    """Data, recipe, budget and machine of its training run (plain JSON)."""
    figures: dict[str, Any] = field(default_factory=dict)
    """Measured figures per category on held-out parts (plain JSON; docs/MODELS.md)."""


def file_sha256(path: str | Path) -> str:
    """SHA-256 of a file's bytes, read in 1 MiB blocks."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def read_registry(path: str | Path | None = None) -> tuple[dict[str, ShippedModel], str | None]:
    """The models of a registry file by name, and the name ``default`` stands for (or None).
    A missing registry is an empty one; a malformed one is an :class:`InputError` naming it.
    ``path`` defaults to paintnet's own (:data:`REGISTRY`)."""
    path = Path(REGISTRY if path is None else path)
    if not path.is_file():
        return {}, None
    try:
        raw = json.loads(path.read_text(encoding="utf-8"))
        models = {
            name: ShippedModel(
                name=name,
                file=path.parent / entry["file"],
                sha256=str(entry["sha256"]),
                size_bytes=int(entry["size_bytes"]),
                summary=str(entry.get("summary", "")),
                categories=tuple(entry.get("categories", ())),
                trained=dict(entry.get("trained", {})),
                figures=dict(entry.get("figures", {})),
            )
            for name, entry in raw["models"].items()
        }
        default = raw.get("default")
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as e:
        raise InputError(
            f"malformed model registry ({type(e).__name__}: {e}); {RESTORE}", path
        ) from None
    if default is not None and default not in models:
        raise InputError(f"its default {default!r} is not one of its models; {RESTORE}", path)
    return models, default


def shipped_models(path: str | Path | None = None) -> dict[str, ShippedModel]:
    """Every shipped model by name, plus ``default`` for the default one when there is one."""
    models, default = read_registry(path)
    if default is not None:
        models = {**models, DEFAULT: models[default]}
    return models


def verified_file(model: ShippedModel) -> Path:
    """The model's file once its size and SHA-256 match the registry's; else an
    :class:`InputError` naming the file and how to restore it."""
    if not model.file.is_file():
        raise InputError(f"shipped model {model.name!r} is missing; {RESTORE}", model.file)
    size = model.file.stat().st_size
    if size != model.size_bytes or file_sha256(model.file) != model.sha256:
        raise InputError(
            f"shipped model {model.name!r} is damaged (its SHA-256 or size, {size} bytes, is not "
            f"the registry's); {RESTORE}",
            model.file,
        )
    return model.file


def resolve_shipped(entry: ShippedModel | str | Path, name: str) -> Path:
    """The checkpoint file behind a registry entry: verified for a :class:`ShippedModel`, as
    given for a plain path (tests and callers with their own registry)."""
    if isinstance(entry, ShippedModel):
        return verified_file(entry)
    file = Path(entry)
    if not file.is_file():
        raise InputError(f"shipped model {name!r} is not installed", file)
    return file


def half_weights(state: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """Floating tensors at half precision, the rest (BatchNorm counters) as they are."""
    return {
        k: (t.detach().cpu().half() if t.is_floating_point() else t.detach().cpu())
        for k, t in state.items()
    }


def write_half_checkpoint(src: str | Path, dst: str | Path) -> dict[str, Any]:
    """Write the weights of checkpoint ``src`` at half precision, with its config, epoch and
    step and nothing else, to ``dst``; returns the registry fields of the new file."""
    ck = load_checkpoint(src)
    save_checkpoint(
        dst,
        model=half_weights(ck["model"]),
        config=ck["config"],
        epoch=ck["epoch"],
        step=ck["step"],
        extra={"source_checkpoint": Path(ck["path"]).name},
        with_rng=False,
    )
    return {
        "file": Path(dst).name,
        "sha256": file_sha256(dst),
        "size_bytes": Path(dst).stat().st_size,
    }


def register_model(
    src: str | Path,
    name: str,
    registry: str | Path | None = None,
    *,
    summary: str,
    categories: tuple[str, ...] | list[str],
    trained: Mapping[str, Any],
    figures: Mapping[str, Any],
    default: bool = True,
) -> ShippedModel:
    """Write checkpoint ``src`` as the half-precision file ``<name>.pt`` beside ``registry``
    and enter it (replacing an entry of that name; the default when ``default``). Maintainers
    run it (``benchmarks/ship_model.py``); the registry is written atomically."""
    from paintnet.io.atomic import atomic_write_text

    path = Path(REGISTRY if registry is None else registry)
    models, current = read_registry(path)
    fields = write_half_checkpoint(src, path.parent / f"{name}.pt")
    entries = {
        n: {
            "file": m.file.name,
            "sha256": m.sha256,
            "size_bytes": m.size_bytes,
            "summary": m.summary,
            "categories": list(m.categories),
            "trained": m.trained,
            "figures": m.figures,
        }
        for n, m in models.items()
        if n != name
    }
    entries[name] = {
        **fields,
        "summary": summary,
        "categories": list(categories),
        "trained": dict(trained),
        "figures": dict(figures),
    }
    doc = {"format": 1, "default": name if default else current, "models": entries}
    atomic_write_text(path, json.dumps(doc, indent=1, sort_keys=False) + "\n")
    return shipped_models(path)[name]


def describe(models: Mapping[str, ShippedModel], default: str | None) -> list[str]:
    """Lines for ``paintnet models``: each model, its file and its held-out figures."""
    if not models:
        return ["no shipped models are installed"]
    lines: list[str] = []
    for name, m in models.items():
        mark = f" (default: --checkpoint {DEFAULT})" if name == default else ""
        lines.append(f"{name}{mark}: {m.summary}")
        lines.append(
            f"  file {m.file.name}, {m.size_bytes / 2**20:.1f} MiB, sha256 {m.sha256[:16]}…; "
            f"categories {', '.join(m.categories) or '-'}"
        )
        for key in ("data", "recipe", "budget", "machine"):
            if key in m.trained:
                lines.append(f"  {key}: {m.trained[key]}")
        rows = m.figures.get("per_category", {})
        if rows:
            lines.append(f"  held-out figures ({m.figures.get('rule', 'docs/MODELS.md')}):")
            for cat, fig in rows.items():
                lines.append("    " + f"{cat:<11}" + ", ".join(f"{k} {v}" for k, v in fig.items()))
    return lines
