"""A run records its train split's seconds per resampled pose and spray seconds per mm² of part
surface; old runs fall back to the fixed time per pose, older ones to constant speed."""

from __future__ import annotations

import json
import logging

import numpy as np
import pytest

from paintnet.conventions import SAMPLE_DT_S
from paintnet.io.layout import list_samples
from paintnet.io.trajectory import read_trajectory
from paintnet.program import Timing
from paintnet.train.config import TrainConfig, build_config
from paintnet.train.loop import train
from tests.helpers.spray_fit import slow_fit


def _slow_seconds_per_pose(path, traj_points: int) -> float:
    """Gun-on time over resampled gun-on intervals, pose by pose."""
    prog = read_trajectory(path)
    si = prog.stroke_index
    idx = np.round(np.linspace(0, len(si) - 1, traj_points)).astype(int)
    spray = sum(SAMPLE_DT_S for i in range(1, len(si)) if si[i] == si[i - 1])
    kept = sum(1 for a, b in zip(idx[:-1], idx[1:]) if si[a] == si[b])
    return spray / kept


def test_run_stores_the_train_splits_mean_seconds_per_pose(box_root, tmp_path):
    run = tmp_path / "run"
    cfg = build_config("tiny", categories="boxes", epochs=1, traj_points=50, precision="fp32")
    train(cfg, box_root, run)
    saved = TrainConfig.from_dict(json.loads((run / "config.json").read_text()))
    splits = json.loads((run / "splits.json").read_text())
    names = set(splits["train"]) | set(splits["val"])
    train_files = [sp.trajectory for sp in list_samples(box_root, ["boxes"], "train")]
    assert len(names) == len(train_files)  # the whole train split, nothing from test
    expected = np.mean([_slow_seconds_per_pose(f, 50) for f in train_files])
    assert saved.seconds_per_pose == pytest.approx(expected)
    assert saved.seconds_per_pose > SAMPLE_DT_S  # 120 recorded poses stand behind 50
    assert saved.program_timing() == Timing.per_pose(saved.seconds_per_pose)
    # spray time against area, fitted on the same parts (tests/data/test_spray_time.py)
    r, p = slow_fit(box_root)
    assert saved.spray_s_per_mm2 == pytest.approx(r) and saved.spray_area_exponent == pytest.approx(
        p
    )


def test_runs_without_seconds_per_pose_load_and_run_at_constant_speed(caplog):
    d = build_config("tiny", categories="boxes").to_dict()
    del d["seconds_per_pose"]
    cfg = TrainConfig.from_dict(d)
    with caplog.at_level(logging.INFO):
        assert cfg.program_timing().rule == "constant-speed"
    assert "constant speed" in caplog.text
