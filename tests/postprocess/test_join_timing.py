"""``paintnet join`` carries the segments' timing into join.json (from prediction.json)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from paintnet.cli import main
from paintnet.io.trajectory import read_trajectory, write_trajectory
from paintnet.program import Program, Timing


def _segments(tmp_path):
    x = np.arange(0, 400, 10.0)
    poses = np.column_stack(
        [x, np.zeros_like(x), np.zeros_like(x), *np.tile([0, 0, -1.0], (len(x), 1)).T]
    )
    segs = [poses[i : i + 4] for i in range(0, len(x) - 3, 3)]  # λ = 4, overlap 1
    pred = tmp_path / "pred"
    pred.mkdir()
    write_trajectory(pred / "trajectory.txt", Program.from_strokes(segs))
    return pred, len(segs)


def test_join_takes_the_timing_of_the_prediction_next_to_the_segments(tmp_path):
    pred, n = _segments(tmp_path)
    (pred / "prediction.json").write_text(json.dumps({"timing": Timing.per_pose(0.02).to_dict()}))
    out = tmp_path / "joined"
    args = ["join", "--segments", str(pred / "trajectory.txt"), "--scale-mm", "500"]
    assert main([*args, "--out", str(out)]) == 0
    info = json.loads((out / "join.json").read_text())
    joined = read_trajectory(out / "trajectory.txt")
    assert joined.num_strokes == 1
    assert Timing.from_dict(info["timing"]) == Timing.per_pose(0.02)
    # joining keeps every pose's share of time: 3 intervals per segment
    assert info["spray_time_s"] == pytest.approx(3 * n * 0.02)
    # resampling the joined stroke keeps its duration as a per-stroke speed
    out2 = tmp_path / "resampled"
    assert main([*args, "--out", str(out2), "--resample-mm", "5"]) == 0
    info2 = json.loads((out2 / "join.json").read_text())
    assert info2["timing"]["rule"] == "per-stroke-speed"
    assert info2["spray_time_s"] == pytest.approx(3 * n * 0.02)
    # without a sidecar (or flags) it is constant speed
    out3 = tmp_path / "const"
    (pred / "prediction.json").unlink()
    assert main([*args, "--out", str(out3)]) == 0
    assert json.loads((out3 / "join.json").read_text())["timing"]["rule"] == "constant-speed"
