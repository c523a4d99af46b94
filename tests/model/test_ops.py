"""Fast FPS / ball query (numba, torch) against the slow obvious versions: exact indices."""

import numpy as np
import pytest
import torch

from paintnet.model.ops import (
    ball_query_numba,
    ball_query_torch,
    fps_numba,
    fps_torch,
    resolve_backend,
)
from paintnet.model.ops_reference import ball_query_reference, fps_reference


@pytest.fixture(scope="module")
def cloud() -> np.ndarray:
    return np.random.default_rng(0).uniform(-1, 1, (3, 700, 3)).astype(np.float32)


@pytest.mark.parametrize("start", [0, 17])
def test_fps_backends_equal_reference(cloud, start):
    ref = fps_reference(torch.from_numpy(cloud), 128, start).numpy()
    assert np.array_equal(fps_numba(cloud, 128, start), ref)
    assert np.array_equal(fps_torch(torch.from_numpy(cloud), 128, start).numpy(), ref)
    assert (ref[:, 0] == start).all()
    assert all(len(set(r)) == 128 for r in ref)  # distinct points


def test_fps_unbatched_and_float64(cloud):
    single = fps_numba(cloud[1].astype(np.float64), 64)
    assert single.shape == (64,)
    ref = fps_reference(torch.from_numpy(cloud[1:2].astype(np.float64)), 64)[0].numpy()
    assert np.array_equal(single, ref)


@pytest.mark.parametrize(("radius", "nsample"), [(0.1, 8), (0.3, 32), (3.5, 16)])
def test_ball_query_backends_equal_reference(cloud, radius, nsample):
    pts = torch.from_numpy(cloud)
    ctr_idx = fps_numba(cloud, 50)
    ctr = np.take_along_axis(cloud, ctr_idx[..., None], axis=1)
    ref = ball_query_reference(pts, torch.from_numpy(ctr), radius, nsample).numpy()
    assert np.array_equal(ball_query_numba(cloud, ctr, radius, nsample), ref)
    got = ball_query_torch(pts, torch.from_numpy(ctr), radius, nsample, chunk_elems=5000)
    assert np.array_equal(got.numpy(), ref)


def test_ball_query_semantics():
    """First nsample in index order within r (inclusive), rest filled with the first found."""
    # binary-exact coordinates, so "exactly at r" is exact in float32
    pts = np.array([[5, 0, 0], [0.25, 0, 0], [0, 0, 0], [0.5, 0, 0], [0.75, 0, 0]], np.float32)
    ctr = np.array([[0, 0, 0], [4.0, 0, 0], [0.625, 0, 0]], np.float32)
    out = ball_query_numba(pts[None], ctr[None], 0.5, 3)[0]
    assert out[0].tolist() == [1, 2, 3]  # point 4 is beyond nsample; 3 sits at exactly r
    assert out[1].tolist() == [0, 0, 0]  # nothing within r: nearest point, repeated
    assert out[2].tolist() == [1, 3, 4]
    out5 = ball_query_numba(pts[None], ctr[None], 0.5, 5)[0]
    assert out5[2].tolist() == [1, 3, 4, 1, 1]
    ref = ball_query_reference(torch.from_numpy(pts[None]), torch.from_numpy(ctr[None]), 0.5, 5)
    assert np.array_equal(ref[0].numpy(), out5)
    tq = ball_query_torch(torch.from_numpy(pts[None]), torch.from_numpy(ctr[None]), 0.5, 7)
    assert tq[0, 2].tolist() == [1, 3, 4, 1, 1, 1, 1]  # nsample > N


def test_backend_resolution():
    assert resolve_backend("auto", "cpu") == "numba"
    assert resolve_backend("auto", "cuda") == "torch"
    with pytest.raises(ValueError):
        resolve_backend("cuda-magic")


def test_numba_keeps_torch_thread_budget(cloud):
    """Numba's OpenMP start-up must not undo torch.set_num_threads (one thread per DDP rank)."""
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(1)
        idx = fps_numba(cloud, 16)
        ball_query_numba(cloud, np.take_along_axis(cloud, idx[..., None], 1), 0.2, 4)
        assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(before)
