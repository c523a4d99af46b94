"""The one model loader: a run folder, a checkpoint file or a shipped model's name -> a network.

Every reader of a trained model (predict, plan, evaluate, the demo, the experiments, and the
trainer when it fine-tunes or resumes) resolves it here, so they accept the same sources and
refuse a bad one with the same one-line :class:`~paintnet.errors.InputError` naming the file:

- a run folder: its ``best.pt``, else its ``last.pt``;
- a checkpoint file (:mod:`paintnet.model.checkpoint`);
- a shipped model's name (:mod:`paintnet.model.shipped`: the registry ``models.json``, its files'
  SHA-256 checked before they are read; ``default`` is the default model). A path that exists
  always wins over a name.

It sits below both ``train`` and ``predict``: the trainer uses predict's batched inference, and
predict reads runs through this module, so neither imports the other's stage for it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from paintnet.errors import InputError
from paintnet.geometry.normalize import Normalization, make_normalization
from paintnet.model.build import build_model
from paintnet.model.checkpoint import checkpoint_file, load_checkpoint
from paintnet.model.run_config import TrainConfig
from paintnet.model.shipped import ShippedModel, resolve_shipped, shipped_models
from paintnet.runtime import resolve_device, resolve_precision

ShippedEntries = Mapping[str, ShippedModel | str | Path]
"""A registry by name: :class:`ShippedModel` entries (checked) or plain checkpoint paths."""


@dataclass(frozen=True)
class ModelSource:
    """Where a model came from: what was asked for and the file that was read."""

    kind: str
    """``run`` (a run folder), ``checkpoint`` (a file) or ``shipped`` (a registry name)."""
    given: str
    """The source as the caller named it."""
    checkpoint: Path
    """The checkpoint file read."""


def resolve_source(source: str | Path, shipped: ShippedEntries | None = None) -> ModelSource:
    """The checkpoint file behind ``source`` (see the module doc); an :class:`InputError` when
    there is none. ``shipped`` defaults to paintnet's registry (:func:`shipped_models`)."""
    path = Path(source)
    if path.is_dir():
        return ModelSource("run", str(source), checkpoint_file(path))
    if path.exists():
        return ModelSource("checkpoint", str(source), path)
    shipped = shipped_models() if shipped is None else shipped
    if str(source) in shipped:
        file = resolve_shipped(shipped[str(source)], str(source))
        return ModelSource("shipped", str(source), file)
    what = "run folder, checkpoint file or shipped model" if shipped else "run folder or file"
    raise InputError(f"checkpoint not found (no {what} of that name)", path)


@dataclass(frozen=True)
class RunCheckpoint:
    """A checkpoint read and its config parsed, before any network is built."""

    config: TrainConfig
    state: dict[str, Any]
    """The checkpoint dict (:func:`paintnet.model.checkpoint.load_checkpoint`)."""
    source: ModelSource

    @property
    def epoch(self) -> int:
        return int(self.state["epoch"])


def open_checkpoint(source: str | Path, shipped: ShippedEntries | None = None) -> RunCheckpoint:
    """Resolve ``source``, read its checkpoint and parse the run's config (an :class:`InputError`
    naming the file when the config does not build in this paintnet)."""
    src = resolve_source(source, shipped)
    state = load_checkpoint(src.checkpoint)
    try:
        config = TrainConfig.from_dict(state["config"])
    except (TypeError, ValueError, KeyError, AttributeError) as e:  # InputError is a ValueError
        why = getattr(e, "message", f"{type(e).__name__}: {e}")
        raise InputError(f"its training config does not build: {why}", src.checkpoint) from None
    return RunCheckpoint(config, state, src)


def _fit_weights(model: nn.Module, weights: dict[str, torch.Tensor], path: Path) -> None:
    """Load ``weights`` strictly, or say in one line how they differ from ``model``'s."""
    own = model.state_dict()
    missing = sorted(set(own) - set(weights))
    unexpected = sorted(set(weights) - set(own))
    shapes = sorted(k for k in set(own) & set(weights) if own[k].shape != weights[k].shape)
    if missing or unexpected or shapes:
        parts = [
            f"{len(names)} {what} (e.g. {names[0]})"
            for names, what in (
                (missing, "missing"),
                (unexpected, "unexpected"),
                (shapes, "of another shape"),
            )
            if names
        ]
        raise InputError(
            "its weights do not fit the network its config builds: " + ", ".join(parts), path
        )
    bad = [k for k, t in weights.items() if t.is_floating_point() and not torch.isfinite(t).all()]
    if bad:
        raise InputError(f"its weights hold NaN or inf ({bad[0]}; a diverged run?)", path)
    model.load_state_dict(weights)


@dataclass
class LoadedRun:
    """A trained model ready for inference, with the config it was trained with."""

    config: TrainConfig
    model: nn.Module
    device: torch.device
    precision: str
    checkpoint: str
    epoch: int
    source: ModelSource | None = None
    """Where it came from (:func:`load_run` always sets it)."""
    format_version: int | None = None
    """The checkpoint's format version."""

    @property
    def run_dir(self) -> str:
        return str(Path(self.checkpoint).parent)

    def normalization(self, vertices_or_points_mm: np.ndarray) -> Normalization:
        """The run's normalisation of one part: its own centre, the run's scale."""
        return normalization_for(self.config, vertices_or_points_mm)


def normalization_for(cfg: TrainConfig, vertices_or_points_mm: np.ndarray) -> Normalization:
    """The normalisation a run of ``cfg`` applies to one part (its own centre, the run's scale:
    per-dataset from the train split, per-mesh from the part, or none)."""
    mode = cfg.data.normalization
    scale = cfg.dataset_scale_mm if mode == "per-dataset" else None
    return make_normalization(vertices_or_points_mm, mode, scale, cfg.data.weight_orient)


def load_run(
    source: str | Path,
    device: str = "cpu",
    precision: str = "auto",
    shipped: ShippedEntries | None = None,
) -> LoadedRun:
    """The model behind ``source`` (a run folder, a checkpoint file, a shipped name), in eval
    mode on ``device``; every failure is an :class:`InputError` naming the file."""
    ck = open_checkpoint(source, shipped)
    path = ck.source.checkpoint
    if ck.config.data.normalization == "per-dataset" and ck.config.dataset_scale_mm is None:
        raise InputError("its config has per-dataset normalisation but no dataset_scale_mm", path)
    try:
        model = build_model(ck.config.model)
    except (InputError, TypeError, ValueError) as e:
        raise InputError(f"its network does not build: {e}", path) from None
    _fit_weights(model, ck.state["model"], path)
    dev = resolve_device(device)
    model.to(dev).eval()
    return LoadedRun(
        ck.config,
        model,
        dev,
        resolve_precision(precision, dev),
        ck.state["path"],
        ck.epoch,
        ck.source,
        int(ck.state["format_version"]),
    )
