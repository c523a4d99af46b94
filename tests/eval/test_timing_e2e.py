"""A trained run's programs carry time: predict's sidecar and exports, evaluate's two PC
columns, simulate --timing-from, and runs saved before timing existed."""

from __future__ import annotations

import csv
import json
import shutil

import numpy as np
import pytest
import torch

from paintnet.cli import main
from paintnet.io.layout import read_split
from paintnet.io.trajectory import read_trajectory
from paintnet.program import Timing


@pytest.fixture(scope="module")
def run_dir(box_root, tmp_path_factory):
    run = tmp_path_factory.mktemp("timing") / "run"
    args = ["-q", "train", "--data", str(box_root), "--category", "boxes", "--preset", "tiny"]
    rc = main([*args, "--epochs", "1", "--precision", "fp32", "--no-progress", "--out", str(run)])
    assert rc == 0
    return run


def _mesh(box_root):
    name = read_split(box_root, "boxes", "test")[0]
    return box_root / "boxes" / name / f"{name}.obj"


def test_prediction_sidecar_and_exports_carry_the_runs_timing(run_dir, box_root, tmp_path):
    out = tmp_path / "pred"
    args = ["-q", "predict", "--checkpoint", str(run_dir), "--mesh", str(_mesh(box_root))]
    assert main([*args, "--out", str(out), "--join", "--format", "csv,json"]) == 0
    info = json.loads((out / "prediction.json").read_text())
    spp = json.loads((run_dir / "config.json").read_text())["seconds_per_pose"]
    timing = Timing.from_dict(info["timing"])
    assert timing == Timing.per_pose(spp)
    joined = read_trajectory(out / "trajectory_joined.txt")
    assert info["timing_program"] == "joined"
    assert info["cycle_time_s"] == pytest.approx(timing.cycle_time_s(joined), rel=1e-4)
    t = [float(r["t_s"]) for r in csv.DictReader((out / "export" / "program.csv").open())]
    np.testing.assert_allclose(t, timing.pose_times_s(joined), rtol=1e-4, atol=1e-5)
    doc = json.loads((out / "export" / "program.json").read_text())
    assert Timing.from_dict(doc["timing"]) == timing
    # simulate takes the timing from the sidecar
    sim = tmp_path / "sim"
    sim_args = ["-q", "simulate", "--mesh", str(_mesh(box_root)), "--no-png", "--max-edge-mm", "80"]
    traj = ["--trajectory", str(out / "trajectory_joined.txt")]
    assert (
        main([*sim_args, *traj, "--timing-from", str(out / "prediction.json"), "--out", str(sim)])
        == 0
    )
    rep = json.loads((sim / "report.json").read_text())
    assert rep["timing"] == "per-pose" and rep["seconds_per_pose"] == pytest.approx(spp)


def test_evaluate_reports_both_pc_rules_and_the_pcd_ruler(run_dir, box_root, tmp_path):
    out = tmp_path / "eval"
    args = ["-q", "evaluate", "--checkpoint", str(run_dir), "--data", str(box_root)]
    assert main([*args, "--max-parts", "1", "--out", str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    cfg = json.loads((run_dir / "config.json").read_text())
    assert m["pcd_traj_points"] == cfg["data"]["traj_points"]
    assert m["pc_timing"]["pc_percent"]["prediction"] == {
        "timing": "per-pose",
        "seconds_per_pose": cfg["seconds_per_pose"],
    }
    assert m["pc_timing"]["pc_percent"]["expert"]["seconds_per_pose"] == 0.004
    assert m["pc_timing"]["pc_constant_speed_percent"]["prediction"]["timing"] == "constant-speed"
    part = m["parts"][0]
    for col in ("pc_percent", "pc_constant_speed_percent"):
        assert part[col] is not None and 0 <= part[col] <= 100
        assert m["mean"][col] == pytest.approx(part[col])
    md = (out / "metrics.md").read_text()
    assert (
        f"PCD (L={cfg['data']['traj_points']})" in md
        and "per-pose" in md
        and "constant speed" in md
    )


def test_a_run_saved_before_timing_predicts_at_constant_speed(run_dir, box_root, tmp_path, capsys):
    old = tmp_path / "old-run"
    shutil.copytree(run_dir, old)
    for name in ("best.pt", "last.pt"):
        ck = torch.load(old / name, weights_only=True, map_location="cpu")
        cfg = json.loads(ck["config_json"])
        cfg.pop("seconds_per_pose")
        cfg["data"].pop("sample_dt_s")
        ck["config_json"] = json.dumps(cfg)
        torch.save(ck, old / name)
    out = tmp_path / "pred"
    args = ["predict", "--checkpoint", str(old), "--mesh", str(_mesh(box_root)), "--out", str(out)]
    assert main(args) == 0  # the CLI logs at INFO to stderr
    info = json.loads((out / "prediction.json").read_text())
    assert info["timing"]["rule"] == "constant-speed"
    assert "no seconds_per_pose" in capsys.readouterr().err
