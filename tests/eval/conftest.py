"""A tiny generated box dataset shared by the training, evaluation and inference tests."""

from __future__ import annotations

import os

import pytest

from tests.helpers.tiny_dataset import write_box_dataset


@pytest.fixture(scope="session")
def box_root(tmp_path_factory):
    """10 boxes (8 train, 2 test), translated away from the origin; preprocessing cache in tmp."""
    base = tmp_path_factory.mktemp("boxes")
    old = os.environ.get("PAINTNET_CACHE")
    os.environ["PAINTNET_CACHE"] = str(base / "cache")
    yield write_box_dataset(base / "data", "boxes", n_train=8, n_test=2, offset_mm=3000.0)
    if old is None:
        os.environ.pop("PAINTNET_CACHE", None)
    else:
        os.environ["PAINTNET_CACHE"] = old
