import json

import numpy as np
import pytest
import trimesh

from paintnet.data.dataset import (
    PaintNetDataset,
    PreprocessConfig,
    collate_samples,
    dataset_scale_mm,
)
from paintnet.data.preprocess import (
    resample_equal_spaced,
    resample_time_uniform,
    sample_part_points,
)
from paintnet.errors import InputError
from paintnet.geometry.normalize import max_vertex_distance_mm
from paintnet.io.layout import read_split, sample_paths
from paintnet.io.mesh import load_mesh
from paintnet.io.trajectory import read_trajectory
from tests.helpers.foundation import write_tiny_dataset

CFG = PreprocessConfig(pc_points=256, n_dense=600, traj_points=120)


@pytest.fixture
def tiny(tmp_path):
    write_tiny_dataset(tmp_path / "root", n=5)
    return tmp_path / "root"


def test_per_dataset_scale_uses_train_only(tiny):
    train = read_split(tiny, "boxes", "train")
    test = read_split(tiny, "boxes", "test")
    expected = np.mean(
        [
            max_vertex_distance_mm(load_mesh(sample_paths(tiny, "boxes", n).mesh).vertices)
            for n in train
        ]
    )
    assert dataset_scale_mm(tiny, ["boxes"]) == pytest.approx(expected)
    with_test = np.mean(
        [
            max_vertex_distance_mm(load_mesh(sample_paths(tiny, "boxes", n).mesh).vertices)
            for n in train + test
        ]
    )
    assert dataset_scale_mm(tiny, ["boxes"]) != pytest.approx(with_test)


def test_dataset_items_and_cache(tiny, tmp_path):
    scale = dataset_scale_mm(tiny, ["boxes"])
    cache = tmp_path / "cache"
    before = sorted(p.relative_to(tiny) for p in tiny.rglob("*"))
    ds = PaintNetDataset(tiny, "boxes", "train", CFG, scale, cache_dir=cache)
    assert len(ds) == 4
    it = ds[0]
    assert it["points"].shape == (256, 3) and it["points"].dtype == np.float32
    assert it["segments"].shape[1:] == (4, 6)
    assert len(it["poses"]) == 120
    np.testing.assert_allclose(np.linalg.norm(it["poses"][:, 3:], axis=1), 0.25, atol=1e-6)
    # Cached on disk, outside the dataset; a fresh dataset reads the same arrays back.
    assert len(list(cache.glob("*.npz"))) == 1
    again = PaintNetDataset(tiny, "boxes", "train", CFG, scale, cache_dir=cache)[0]
    for k in ("points", "segments", "poses"):
        np.testing.assert_array_equal(it[k], again[k])
    assert sorted(p.relative_to(tiny) for p in tiny.rglob("*")) == before  # nothing written
    # Another seed gives another point subset, and another cache entry.
    other = PaintNetDataset(
        tiny,
        "boxes",
        "train",
        PreprocessConfig(**{**CFG.to_dict(), "seed": 1}),
        scale,
        cache_dir=cache,
    )[0]
    assert not np.array_equal(other["points"], it["points"])
    # Denormalising the poses gives back the file's poses (time-uniform subset).
    from paintnet.geometry.normalize import Normalization

    norm = Normalization.from_dict(it["normalization"])
    prog = read_trajectory(sample_paths(tiny, "boxes", it["name"]).trajectory)
    mm = norm.poses_from_model(it["poses"].astype(np.float64))
    idx = np.round(np.linspace(0, prog.num_poses - 1, 120)).astype(int)
    np.testing.assert_allclose(mm[:, :3], prog.poses[idx, :3], atol=1e-3)


def test_collate_pads_with_lengths(tiny, tmp_path):
    ds = PaintNetDataset(tiny, "boxes", "train", CFG, 900.0, cache_dir=tmp_path / "c")
    batch = collate_samples([ds[0], ds[1]])
    assert batch["points"].shape == (2, 256, 3)
    for k in range(2):
        n = int(batch["num_segments"][k])
        assert n == len(ds[k]["segments"])
        assert float(batch["segments"][k, n:].abs().sum()) == 0.0


def test_cache_inside_dataset_is_refused(tiny):
    with pytest.raises(InputError, match="outside"):
        PaintNetDataset(tiny, "boxes", "train", CFG, 900.0, cache_dir=tiny / "boxes" / "cache")


def test_resampling():
    poses = np.zeros((10, 6))
    poses[:, 0] = np.arange(10)
    sidx = np.repeat([0, 1], 5)
    p, s = resample_time_uniform(poses, sidx, 4)
    assert p[:, 0].tolist() == [0, 3, 6, 9] and s.tolist() == [0, 0, 1, 1]
    p, s = resample_time_uniform(poses, sidx, 50)
    assert len(p) == 10  # never repeats poses
    p, s = resample_equal_spaced(poses, sidx, 1.5)
    # Per stroke: keep first, then every pose > 1.5 from the last kept.
    assert p[:, 0].tolist() == [0, 2, 4, 5, 7, 9]


def test_sampled_points_lie_on_the_surface():
    mesh = trimesh.creation.box(extents=[500, 300, 200])
    pts = sample_part_points(mesh, 300, 800, seed=0)
    assert pts.shape == (300, 3)
    _, dist, _ = trimesh.proximity.closest_point(mesh, pts)
    assert dist.max() < 1e-6
    np.testing.assert_array_equal(pts, sample_part_points(mesh, 300, 800, seed=0))


def test_split_errors(tiny):
    cat = tiny / "boxes"
    names = json.loads((cat / "train_split.json").read_text())
    (cat / "train_split.json").write_text(json.dumps([*names, "ghost"]))
    with pytest.raises(InputError, match="ghost"):
        read_split(tiny, "boxes", "train")
    (cat / "train_split.json").write_text("{not json")
    with pytest.raises(InputError, match="JSON"):
        read_split(tiny, "boxes", "train")
    (cat / "test_split.json").unlink()
    with pytest.raises(InputError, match="split file missing"):
        read_split(tiny, "boxes", "test")
    with pytest.raises(InputError, match="category"):
        read_split(tiny, "nothere", "train")
