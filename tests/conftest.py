import numpy as np
import pytest

from tests.helpers.tiny_dataset import write_box_dataset


@pytest.fixture(autouse=True, scope="session")
def _preprocessing_cache_in_tmp(tmp_path_factory):
    """Keep the dataset cache of every test in a temporary folder, never in ~/.cache."""
    mp = pytest.MonkeyPatch()
    mp.setenv("PAINTNET_CACHE", str(tmp_path_factory.mktemp("paintnet-cache")))
    yield
    mp.undo()


@pytest.fixture
def rng():
    return np.random.default_rng(0)


@pytest.fixture(scope="session")
def box_root(tmp_path_factory):
    """10 boxes (8 train, 2 test), translated away from the origin, shared by the training,
    evaluation and inference tests."""
    base = tmp_path_factory.mktemp("boxes")
    return write_box_dataset(base / "data", "boxes", n_train=8, n_test=2, offset_mm=3000.0)
