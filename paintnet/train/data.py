"""The data side of training: the train/validation split and the training targets.

The validation set is carved from the *train* split (seeded, per category, at least one sample),
so the test split never influences a run. Samples are preprocessed once (with the on-disk cache)
and kept in memory with their neighbourhoods (:class:`paintnet.model.samples.SampleSet`); the
multi-path baseline's fixed-size target strokes are added here, since only its loss needs them.
"""

from __future__ import annotations

import hashlib
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from paintnet.data.dataset import PaintNetDataset
from paintnet.errors import InputError
from paintnet.losses.multipath import strokes_to_fixed
from paintnet.model.config import ModelConfig
from paintnet.model.samples import SampleSet, load_samples
from paintnet.train.config import TrainConfig

log = logging.getLogger(__name__)


def _rng(seed: int, purpose: str, category: str) -> np.random.Generator:
    tag = int.from_bytes(hashlib.sha256(f"{purpose}/{category}".encode()).digest()[:8], "little")
    return np.random.default_rng([int(seed), tag])


def carve_validation(
    names: list[str], val_fraction: float, seed: int, category: str = ""
) -> tuple[list[str], list[str]]:
    """Seeded split of one category's train names into ``(train, val)``; ``val`` has >= 1 name.

    Both lists keep the split file's order. A category with a single sample gives no
    validation sample (the caller checks that the union has at least one).
    """
    n = len(names)
    if n < 2:
        return list(names), []
    n_val = min(n - 1, max(1, int(round(val_fraction * n))))
    perm = _rng(seed, "val", category).permutation(n)
    val_idx = set(perm[:n_val].tolist())
    train = [s for i, s in enumerate(names) if i not in val_idx]
    val = [s for i, s in enumerate(names) if i in val_idx]
    return train, val


def take_fraction(names: list[str], fraction: float, seed: int, category: str = "") -> list[str]:
    """Seeded shuffle + truncation to ``round(fraction * n)`` names (>= 1), in split order."""
    if fraction >= 1.0 or not names:
        return list(names)
    n_keep = max(1, int(round(fraction * len(names))))
    keep = set(_rng(seed, "fraction", category).permutation(len(names))[:n_keep].tolist())
    return [s for i, s in enumerate(names) if i in keep]


@dataclass
class RunSplits:
    """Which samples (``category/name``) a run trains and validates on."""

    train: list[str]
    val: list[str]

    def to_dict(self) -> dict[str, list[str]]:
        return {"train": list(self.train), "val": list(self.val)}


def make_splits(root: str | Path, cfg: TrainConfig) -> RunSplits:
    """Train/val names per category from the train split files (the test split is not read)."""
    from paintnet.io.layout import read_split

    train: list[str] = []
    val: list[str] = []
    for cat in cfg.categories:
        names = read_split(root, cat, "train")
        tr, va = carve_validation(names, cfg.val_fraction, cfg.seed, cat)
        tr = take_fraction(tr, cfg.train_fraction, cfg.seed, cat)
        train += [f"{cat}/{n}" for n in tr]
        val += [f"{cat}/{n}" for n in va]
    if not val:
        raise InputError("the train split is too small to hold out a validation sample", root)
    if len(train) < 2:
        raise InputError(
            f"only {len(train)} training sample(s) left after the validation split; "
            "BatchNorm needs batches of at least 2",
            root,
        )
    return RunSplits(train, val)


def build_sample_sets(
    root: str | Path, cfg: TrainConfig, splits: RunSplits
) -> tuple[SampleSet, SampleSet]:
    """Load the train and validation samples of ``splits`` (preprocessed with ``cfg.data``)."""
    ds = PaintNetDataset(root, list(cfg.categories), "train", cfg.data, cfg.dataset_scale_mm)
    where = {f"{sp.category}/{sp.name}": i for i, sp in enumerate(ds.samples)}
    ds.prefetch([where[k] for k in splits.train + splits.val], workers=cfg.data_workers)
    tr = load_samples(ds, [where[k] for k in splits.train], cfg.model)
    va = load_samples(ds, [where[k] for k in splits.val], cfg.model)
    for samples in (tr, va):
        add_fixed_strokes(samples, cfg.model)
    return tr, va


def add_fixed_strokes(samples: SampleSet, model_cfg: ModelConfig) -> None:
    """Give each item the multi-path loss's fixed-size target strokes (multipath runs only)."""
    if model_cfg.kind != "multipath":
        return
    for it in samples.items:
        fixed, count = strokes_to_fixed(
            it["poses"], it["pose_stroke"], model_cfg.num_strokes, model_cfg.stroke_points
        )
        it["fixed_strokes"], it["num_fixed"] = fixed, count
