"""``PaintNetDataset.prefetch``: the process pool gives the same items as one-by-one loading."""

from __future__ import annotations

import numpy as np

from paintnet.data.dataset import PaintNetDataset, PreprocessConfig, dataset_scale_mm


def test_prefetch_in_processes_equals_getitem_and_fills_the_cache(box_root, tmp_path):
    cfg = PreprocessConfig(pc_points=128, n_dense=512, traj_points=60)
    scale = dataset_scale_mm(box_root, ["boxes"])
    fast = PaintNetDataset(box_root, "boxes", "train", cfg, scale, cache_dir=tmp_path / "a")
    fast.prefetch(workers=2)
    slow = PaintNetDataset(box_root, "boxes", "train", cfg, scale, use_cache=False)
    for i in range(len(slow)):
        a, b = fast[i], slow[i]
        assert a.keys() == b.keys()
        for k, v in b.items():
            if isinstance(v, np.ndarray):
                assert np.array_equal(a[k], v), k
            else:
                assert a[k] == v, k
    assert len(list((tmp_path / "a").glob("*.npz"))) == len(slow)
    again = PaintNetDataset(box_root, "boxes", "train", cfg, scale, cache_dir=tmp_path / "a")
    again.prefetch(workers=2)  # everything cached: read, nothing recomputed
    assert np.array_equal(again[0]["points"], slow[0]["points"])
