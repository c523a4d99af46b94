"""The data an experiment trains on: generated synthetic parts, or a *view* of a user's dataset.

A view is a folder in the experiment's output with one symlink per chosen sample folder and its
own split files, so a study can restrict a split (``max_train``, a few-shot subset of a given
seed) without copying parts and without ever writing into the user's dataset. Every trainer or
evaluator that reads the PaintNet layout (:mod:`paintnet.io.layout`) reads a view unchanged.
"""

from __future__ import annotations

import json
import logging
import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from paintnet.conventions import CATEGORIES
from paintnet.errors import InputError
from paintnet.io.atomic import atomic_write_text
from paintnet.io.layout import read_split, sample_paths

log = logging.getLogger(__name__)


def resolve_categories(root: Path, wanted: Sequence[str] | None = None) -> dict[str, str]:
    """Map the paper's category names to dataset folders (``cuboids`` -> ``cuboids-v1``).

    ``wanted`` lists folder names in the paper's order (cuboids, windows, shelves, containers);
    without it, each paper category is matched to ``ROOT/<name>`` or ``ROOT/<name>-*``.
    """
    if wanted:
        wanted = list(wanted)
        if len(wanted) != len(set(wanted)):
            raise InputError(f"--categories lists a category twice: {wanted}")
        out: dict[str, str] = {}
        for folder in wanted:
            if not (root / folder).is_dir():
                raise InputError(f"category folder {folder!r} not found", root)
            base = folder.split("-")[0]
            out[base if base in CATEGORIES and base not in out else folder] = folder
        return out
    out = {}
    for cat in CATEGORIES:
        if (root / cat).is_dir():
            out[cat] = cat
            continue
        matches = sorted(p.name for p in root.glob(f"{cat}-*") if p.is_dir())
        if matches:
            out[cat] = matches[-1]
    if not out:
        raise InputError(f"no category folder of {list(CATEGORIES)} found", root)
    return out


def subset_names(names: list[str], fraction: float, seed: int, minimum: int = 3) -> list[str]:
    """A seeded random ``fraction`` of ``names``, in split order.

    At least ``minimum`` names (3: the trainer holds one out for validation and BatchNorm needs
    two to train on).
    """
    if not 0 < fraction <= 1:
        raise InputError(f"fraction must be in (0, 1], got {fraction}")
    n = max(minimum, round(fraction * len(names)))
    if n >= len(names):
        return list(names)
    rng = np.random.default_rng([seed, round(fraction * 1e6)])
    keep = set(rng.choice(len(names), size=n, replace=False).tolist())
    return [nm for i, nm in enumerate(names) if i in keep]


def make_view(
    view_root: Path,
    source_root: Path,
    splits: dict[str, dict[str, list[str]]],
) -> Path:
    """Write a view: ``splits[folder][split] = names`` linked from ``source_root``.

    Idempotent: rerunning with the same content leaves the view as it is.
    """
    view_root = Path(view_root)
    src = Path(source_root).resolve()
    for folder, by_split in splits.items():
        cat_dir = view_root / folder
        cat_dir.mkdir(parents=True, exist_ok=True)
        for split, names in by_split.items():
            for n in names:
                link = cat_dir / n
                target = sample_paths(src, folder, n).folder
                if link.is_symlink() and Path(os.readlink(link)) == target:
                    continue
                if link.is_symlink() or link.exists():
                    link.unlink()
                link.symlink_to(target, target_is_directory=True)
            split_path = cat_dir / f"{split}_split.json"
            text = json.dumps(list(names)) + "\n"
            if not split_path.is_file() or split_path.read_text(encoding="utf-8") != text:
                atomic_write_text(split_path, text)
    return view_root


def limited_view(
    view_root: Path,
    source_root: Path,
    folders: Sequence[str],
    max_train: int | None,
    max_test: int | None,
) -> Path:
    """The source itself when no limit bites, else a view with the first N of each split."""
    splits: dict[str, dict[str, list[str]]] = {}
    needed = False
    for f in folders:
        tr = read_split(source_root, f, "train")
        te = read_split(source_root, f, "test")
        if (max_train is not None and len(tr) > max_train) or (
            max_test is not None and len(te) > max_test
        ):
            needed = True
        splits[f] = {
            "train": tr[:max_train] if max_train is not None else tr,
            "test": te[:max_test] if max_test is not None else te,
        }
    if not needed:
        return Path(source_root)
    log.info(
        "using a view of %s limited to %s train / %s test parts per category",
        source_root,
        max_train,
        max_test,
    )
    return make_view(view_root, source_root, splits)


def generate_synthetic(
    out_root: Path, categories: Sequence[str], n_train: int | None, n_test: int, seed: int
) -> Path:
    """Generate the synthetic data set (PaintNet layout) unless it is already complete.

    The generator splits 80/20, so enough samples are made for ``n_train`` train parts and at
    least ``n_test`` test parts; :func:`limited_view` trims the splits to the budget afterwards.
    ``n_train=None`` generates the real PaintNet's sample counts.
    """
    from paintnet.synth.generate import TRAIN_FRACTION, generate_dataset

    out_root = Path(out_root)
    num = None
    if n_train is not None:
        num = max(math.ceil(n_train / TRAIN_FRACTION), n_train + n_test)
        while num - round(TRAIN_FRACTION * num) < n_test:
            num += 1
    for cat in categories:
        done = out_root / cat / ".complete"
        if done.is_file():
            continue
        log.info(
            "generating %s synthetic %s parts into %s", num or "the paper's count of", cat, out_root
        )
        stats = generate_dataset(out_root, cat, num_samples=num, seed=seed, overwrite=True)
        atomic_write_text(
            done, json.dumps({"num_samples": num, "seed": seed, "stats": stats.to_dict()}) + "\n"
        )
    return out_root
