"""A trained run's programs carry time: predict's sidecar and exports (part-scaled: the run's
spray seconds per mm² × the part's area), evaluate's two PC columns, simulate --timing-from,
and runs saved before each timing rule existed."""

from __future__ import annotations

import csv
import json
import shutil

import numpy as np
import pytest
import torch

from paintnet.cli import main
from paintnet.io.layout import read_split
from paintnet.io.mesh import load_mesh
from paintnet.io.trajectory import read_trajectory
from paintnet.program import Timing
from paintnet.train.config import TrainConfig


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


def _spray_time(cfg: dict, area_mm2: float) -> float:
    """r · 1 m² · (A / 1 m²)^p from a config.json's fit, by hand."""
    return cfg["spray_s_per_mm2"] * 1e6 * (area_mm2 / 1e6) ** cfg["spray_area_exponent"]


def _part_timing(run_dir, mesh_path) -> Timing:
    """T(area) / intervals per pose, from the run's config and the mesh, by hand."""
    cfg = json.loads((run_dir / "config.json").read_text())
    k, lam = TrainConfig.from_dict(cfg).model.output_shape
    area = load_mesh(mesh_path, check_scale=False).area
    return Timing.per_pose(_spray_time(cfg, area) / (k * (lam - 1)))


def test_prediction_sidecar_and_exports_carry_the_runs_timing(run_dir, box_root, tmp_path):
    out = tmp_path / "pred"
    args = ["-q", "predict", "--checkpoint", str(run_dir), "--mesh", str(_mesh(box_root))]
    assert main([*args, "--out", str(out), "--join", "--format", "csv,json"]) == 0
    info = json.loads((out / "prediction.json").read_text())
    timing = Timing.from_dict(info["timing"])
    spp = _part_timing(run_dir, _mesh(box_root)).seconds_per_pose
    assert timing.rule == "per-pose" and timing.seconds_per_pose == pytest.approx(spp, rel=1e-12)
    basis = info["timing_basis"]
    assert basis["rule"] == "part-area" and basis["fallback"] is None
    cfg = json.loads((run_dir / "config.json").read_text())
    assert basis["spray_time_s"] == pytest.approx(_spray_time(cfg, basis["part_area_mm2"]))
    segments = read_trajectory(out / "trajectory.txt")
    assert timing.spray_time_s(segments) == pytest.approx(basis["spray_time_s"])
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
        "rule": "part-area",
        "spray_s_per_mm2": cfg["spray_s_per_mm2"],
        "spray_area_exponent": cfg["spray_area_exponent"],
    }
    assert m["pc_timing"]["pc_percent"]["expert"]["seconds_per_pose"] == 0.004
    assert m["pc_timing"]["pc_constant_speed_percent"]["prediction"]["timing"] == "constant-speed"
    part = m["parts"][0]
    mesh = box_root / "boxes" / part["name"] / f"{part['name']}.obj"
    assert part["seconds_per_pose"] == pytest.approx(_part_timing(run_dir, mesh).seconds_per_pose)
    area = load_mesh(mesh, check_scale=False).area
    expert = read_trajectory(mesh.with_name("trajectory.txt"))
    assert part["spray_time_s"]["prediction"] == pytest.approx(_spray_time(cfg, area))
    assert part["spray_time_s"]["expert"] == pytest.approx(
        Timing.per_pose(0.004).spray_time_s(expert)
    )
    assert m["mean"]["spray_time_ratio"] == pytest.approx(
        part["spray_time_s"]["prediction"] / part["spray_time_s"]["expert"]
    )
    for col in ("pc_percent", "pc_constant_speed_percent"):
        assert part[col] is not None and 0 <= part[col] <= 100
        assert m["mean"][col] == pytest.approx(part[col])
    md = (out / "metrics.md").read_text()
    assert (
        f"PCD (L={cfg['data']['traj_points']})" in md
        and "per-pose" in md
        and "constant speed" in md
    )


def _old_run(run_dir, old, *drop):
    """A copy of ``run_dir`` whose checkpoints' configs lack the keys ``drop`` (older code)."""
    shutil.copytree(run_dir, old)
    for name in ("best.pt", "last.pt"):
        ck = torch.load(old / name, weights_only=True, map_location="cpu")
        cfg = json.loads(ck["config_json"])
        for key in drop:
            if key == "sample_dt_s":
                cfg["data"].pop(key)
            else:
                cfg.pop(key)
        ck["config_json"] = json.dumps(cfg)
        torch.save(ck, old / name)
    return old


def test_a_run_saved_before_timing_predicts_at_constant_speed(run_dir, box_root, tmp_path, capsys):
    drop = ("seconds_per_pose", "spray_s_per_mm2", "spray_area_exponent", "sample_dt_s")
    old = _old_run(run_dir, tmp_path / "old-run", *drop)
    out = tmp_path / "pred"
    args = ["predict", "--checkpoint", str(old), "--mesh", str(_mesh(box_root)), "--out", str(out)]
    assert main(args) == 0  # the CLI logs at INFO to stderr
    info = json.loads((out / "prediction.json").read_text())
    assert info["timing"]["rule"] == "constant-speed"
    assert info["timing_basis"]["rule"] == "constant-speed"
    assert "no seconds_per_pose" in capsys.readouterr().err


def test_a_run_saved_before_part_scaling_keeps_its_fixed_time_per_pose(
    run_dir, box_root, tmp_path, capsys
):
    old = _old_run(run_dir, tmp_path / "old-run", "spray_s_per_mm2", "spray_area_exponent")
    spp = json.loads((run_dir / "config.json").read_text())["seconds_per_pose"]
    out = tmp_path / "pred"
    args = ["predict", "--checkpoint", str(old), "--mesh", str(_mesh(box_root)), "--out", str(out)]
    assert main(args) == 0
    info = json.loads((out / "prediction.json").read_text())
    assert Timing.from_dict(info["timing"]) == Timing.per_pose(spp)
    assert info["timing_basis"]["rule"] == "train-mean"
    err = capsys.readouterr().err
    assert err.count("no spray_s_per_mm2") == 1 and "same spray time on every part" in err


def _predict(run_dir, out, *source: str) -> dict:
    assert main(["predict", "--checkpoint", str(run_dir), *source, "--out", str(out)]) == 0
    return json.loads((out / "prediction.json").read_text())


def test_a_doubled_part_sprays_2_to_the_p_as_long_and_a_cloud_keeps_the_fixed_rule(
    run_dir, box_root, tmp_path, capsys
):
    mesh = load_mesh(_mesh(box_root), check_scale=False)
    big = mesh.copy()
    big.apply_scale(np.sqrt(2.0))  # twice the area
    big.export(tmp_path / "big.obj")
    small = _predict(run_dir, tmp_path / "small", "--mesh", str(_mesh(box_root)))
    double = _predict(run_dir, tmp_path / "big", "--mesh", str(tmp_path / "big.obj"))
    p = json.loads((run_dir / "config.json").read_text())["spray_area_exponent"]
    assert double["spray_time_s"] == pytest.approx(2.0**p * small["spray_time_s"], rel=1e-6)
    capsys.readouterr()
    np.save(tmp_path / "cloud.npy", mesh.sample(3000))
    cloud = _predict(run_dir, tmp_path / "cloud", "--points", str(tmp_path / "cloud.npy"))
    spp = json.loads((run_dir / "config.json").read_text())["seconds_per_pose"]
    assert cloud["timing_basis"]["rule"] == "train-mean"
    assert cloud["timing_basis"]["part_area_mm2"] is None
    assert Timing.from_dict(cloud["timing"]) == Timing.per_pose(spp)
    assert "area is unknown" in capsys.readouterr().err
