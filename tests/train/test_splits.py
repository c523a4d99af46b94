"""The validation split is carved from train, seeded, never touching test."""

from __future__ import annotations

import pytest

from paintnet.io.layout import read_split
from paintnet.train.config import build_config
from paintnet.train.data import carve_validation, make_splits, take_fraction


def test_carve_validation_is_a_seeded_partition():
    names = [f"s{i}" for i in range(23)]
    tr, va = carve_validation(names, 0.1, seed=5, category="c")
    assert len(va) == 2 and set(tr) | set(va) == set(names) and not set(tr) & set(va)
    assert (tr, va) == carve_validation(names, 0.1, seed=5, category="c")
    assert len(carve_validation(names[:3], 0.01, 0)[1]) == 1  # at least one
    assert carve_validation(names[:1], 0.5, 0) == (names[:1], [])


def test_train_fraction_is_a_seeded_subset():
    names = [f"s{i}" for i in range(40)]
    kept = take_fraction(names, 0.25, seed=1)
    assert len(kept) == 10 and set(kept) <= set(names)
    assert kept == take_fraction(names, 0.25, seed=1)
    assert take_fraction(names, 1.0, seed=1) == names
    assert len(take_fraction(names, 0.001, seed=1)) == 1


def test_run_splits_never_overlap_test(box_root):
    cfg = build_config("tiny", categories="boxes", val_fraction=0.25)
    sp = make_splits(box_root, cfg)
    train = {f"boxes/{n}" for n in read_split(box_root, "boxes", "train")}
    test = {f"boxes/{n}" for n in read_split(box_root, "boxes", "test")}
    assert set(sp.val) <= train and set(sp.train) <= train
    assert not set(sp.val) & set(sp.train)
    assert not (set(sp.val) | set(sp.train)) & test
    assert len(sp.val) == 2


def test_joint_training_splits_per_category_and_one_scale_over_the_union(tmp_path):
    import numpy as np

    from paintnet.geometry.normalize import max_vertex_distance_mm
    from paintnet.io.mesh import load_mesh
    from paintnet.train.loop import _resolve_scale
    from tests.helpers.tiny_dataset import write_box_dataset

    root = write_box_dataset(tmp_path, "boxes", n_train=6, n_test=1, seed=1)
    write_box_dataset(tmp_path, "crates", n_train=4, n_test=1, seed=2)
    cfg = build_config("tiny", categories="boxes,crates")
    sp = make_splits(root, cfg)
    assert {s.split("/")[0] for s in sp.val} == {"boxes", "crates"}  # >= 1 per category
    assert len(sp.train) + len(sp.val) == 10
    scale = _resolve_scale(cfg, root).dataset_scale_mm
    meshes = [
        root / c / n / f"{n}.obj" for c in ("boxes", "crates") for n in read_split(root, c, "train")
    ]
    expected = np.mean([max_vertex_distance_mm(load_mesh(m).vertices) for m in meshes])
    assert scale == pytest.approx(expected)
