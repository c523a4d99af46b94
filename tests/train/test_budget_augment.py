"""Time-budgeted training and the program-preserving augmentation."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch

from paintnet.train.augment import augment_batch
from paintnet.train.budget import BUDGET_LR_FLOOR, Budget, budget_lr_factor
from paintnet.train.config import build_config
from paintnet.train.loop import train


def test_budget_lr_is_a_cosine_from_one_to_the_floor():
    xs = np.linspace(-0.1, 1.2, 60)
    f = np.array([budget_lr_factor(x) for x in xs])
    assert f[0] == pytest.approx(1.0) and f[-1] == pytest.approx(BUDGET_LR_FLOOR)
    assert (np.diff(f) <= 1e-12).all()
    assert budget_lr_factor(0.5) == pytest.approx((1 + BUDGET_LR_FLOOR) / 2)


def test_budget_stops_when_the_next_epoch_and_a_validation_would_not_fit():
    b = Budget(100.0, start=0.0)
    b.start_fit(now=10.0)  # 10 s of data loading
    b.epoch_done()
    b.last_val_s = 5.0
    assert b.fits_another(now=40.0)  # pace 30 s: 40 + 30 + 5 <= 100
    assert not b.fits_another(now=70.0)  # pace 60 s
    resumed = Budget(100.0, used_before_s=90.0, start=0.0)
    assert resumed.used(now=5.0) == 95.0 and resumed.lr_factor(now=10.0) == pytest.approx(
        BUDGET_LR_FLOOR
    )


def test_a_budgeted_run_stops_cleanly_and_saves(box_root, tmp_path):
    cfg = build_config(
        "tiny",
        categories="boxes",
        epochs=100000,
        eval_every=50,
        precision="fp32",
        time_budget_min=0.01,  # spent by data loading: one epoch
    )
    run = tmp_path / "run"
    summary = train(cfg, box_root, run)
    assert summary["stopped_by_budget"] and 1 <= summary["steps"] < 100000
    assert (run / "last.pt").is_file() and (run / "best.pt").is_file()
    rows = (run / "log.csv").read_text().splitlines()
    header = rows[0].split(",")
    last = dict(zip(header, rows[-1].split(","), strict=True))
    assert last["val_pcd"] not in ("", "nan")  # the last epoch was validated
    assert json.loads((run / "summary.json").read_text())["stopped_by_budget"]


def _batch(rng):
    b, n, s, lam, m = 3, 50, 7, 4, 20
    seg = rng.normal(size=(b, s, lam, 6))
    seg[..., 3:] /= np.linalg.norm(seg[..., 3:], axis=-1, keepdims=True) / 0.25
    seg[2, 5:] = 0.0  # padding
    poses = rng.normal(size=(b, m, 6))
    poses[..., 3:] /= np.linalg.norm(poses[..., 3:], axis=-1, keepdims=True) / 0.25
    return {
        "points": torch.tensor(rng.normal(size=(b, n, 3)), dtype=torch.float32),
        "segments": torch.tensor(seg, dtype=torch.float32),
        "poses": torch.tensor(poses, dtype=torch.float32),
    }


def _slow(batch, out):
    """Recover each sample's transform from its points and check poses/segments follow it."""
    for i in range(batch["points"].shape[0]):
        p0, p1 = batch["points"][i].double().numpy(), out["points"][i].double().numpy()
        a, *_ = np.linalg.lstsq(p0, p1, rcond=None)  # p1 = p0 @ a
        k = abs(np.linalg.det(a)) ** (1 / 3)
        r = a / k  # orthogonal, z column untouched
        assert np.allclose(r @ r.T, np.eye(3), atol=1e-5) and np.isclose(abs(r[2, 2]), 1.0)
        flipped = np.linalg.det(r) < 0
        q0, q1 = batch["poses"][i].double().numpy(), out["poses"][i].double().numpy()
        assert np.allclose(q0[:, :3] @ a, q1[:, :3], atol=1e-4)
        assert np.allclose(q0[:, 3:] @ r, q1[:, 3:], atol=1e-5)  # directions: no scaling
        s0, s1 = batch["segments"][i].double().numpy(), out["segments"][i].double().numpy()
        want = np.concatenate([s0[..., :3] @ a, s0[..., 3:] @ r], axis=-1)
        if flipped:
            want = want[:, ::-1]  # the expert's handedness: each segment runs the other way
        assert np.allclose(want, s1, atol=1e-4)


def test_augmentation_moves_cloud_poses_and_segments_together(rng):
    batch = _batch(rng)
    assert augment_batch(batch) is batch  # off: identity
    flips = 0
    for step in range(6):
        out = augment_batch(batch, rotate_deg=180, mirror=True, scale=0.1, seed=3, step=step)
        _slow(batch, out)
        assert (out["segments"][2, 5:] == 0).all()  # padding stays zero
        flips += int(
            sum(
                np.linalg.det(
                    np.linalg.lstsq(
                        batch["points"][i].double().numpy(),
                        out["points"][i].double().numpy(),
                        rcond=None,
                    )[0]
                )
                < 0
                for i in range(3)
            )
        )
    assert 0 < flips < 18  # some samples mirrored, not all
    a = augment_batch(batch, rotate_deg=30, seed=1, step=4)
    b = augment_batch(batch, rotate_deg=30, seed=1, step=4)
    assert torch.equal(a["points"], b["points"])  # (seed, step) fixes the draw: exact resume
    ang = math.degrees(
        math.atan2(
            *np.linalg.lstsq(batch["points"][0].numpy(), a["points"][0].numpy(), rcond=None)[0][
                0, [1, 0]
            ]
        )
    )
    assert abs(ang) <= 30.0 + 1e-3


def test_medoid_of_many_programs_is_taken_among_an_even_subset(rng):
    from paintnet.train.template import medoid_index

    sets = [rng.normal(size=(30, 6)) + 0.01 * k for k in range(40)]
    full = medoid_index(sets)
    assert medoid_index(sets, max_programs=40) == full  # no subset when all fit
    pick = np.round(np.linspace(0, 39, 8)).astype(int)
    sub = medoid_index(sets, max_programs=8)
    assert sub in pick and sub == pick[medoid_index([sets[i] for i in pick])]
