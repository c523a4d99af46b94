"""train -> evaluate -> predict through the CLI on a tiny generated dataset, and the mm frame."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh

from paintnet.cli import main
from paintnet.geometry.normalize import Normalization
from paintnet.io.layout import read_split
from paintnet.io.trajectory import read_trajectory
from paintnet.losses.pcd import part_pcd
from paintnet.predict import load_run, predict_cloud


@pytest.fixture(scope="module")
def run_dir(box_root, tmp_path_factory):
    run = tmp_path_factory.mktemp("e2e") / "run"
    rc = main(
        [
            "-q",
            "train",
            "--data",
            str(box_root),
            "--category",
            "boxes",
            "--preset",
            "tiny",
            "--epochs",
            "2",
            "--precision",
            "fp32",
            "--no-progress",
            "--out",
            str(run),
        ]
    )
    assert rc == 0
    return run


def test_evaluate_writes_metrics_for_every_test_part(run_dir, box_root, tmp_path):
    out = tmp_path / "eval"
    assert (
        main(
            [
                "-q",
                "evaluate",
                "--checkpoint",
                str(run_dir),
                "--data",
                str(box_root),
                "--category",
                "boxes",
                "--split",
                "test",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    m = json.loads((out / "metrics.json").read_text())
    names = read_split(box_root, "boxes", "test")
    assert [p["name"] for p in m["parts"]] == names
    assert set(m["mean"]) >= {"pcd", "pc_percent"}
    assert m["mean"]["pcd"] == pytest.approx(np.mean([p["pcd"] for p in m["parts"]]))
    for p in m["parts"]:
        assert p["pcd"] > 0 and set(p) >= {"name", "pcd", "pc_percent"}
        if p["pc_percent"] is not None:
            assert 0.0 <= p["pc_percent"] <= 100.0
    assert "| **mean**" in (out / "metrics.md").read_text()


def test_evaluation_pcd_uses_all_gt_poses(run_dir, box_root, tmp_path):
    """Recompute one part's PCD by hand from predict's outputs and the full resampled GT."""
    from paintnet.data.dataset import PaintNetDataset

    out = tmp_path / "eval"
    main(
        [
            "-q",
            "evaluate",
            "--checkpoint",
            str(run_dir),
            "--data",
            str(box_root),
            "--no-coverage",
            "--out",
            str(out),
        ]
    )
    m = json.loads((out / "metrics.json").read_text())
    run = load_run(run_dir, precision=m["precision"])
    ds = PaintNetDataset(box_root, ["boxes"], "test", run.config.data, run.config.dataset_scale_mm)
    name = ds.samples[0].name
    pred_dir = tmp_path / "pred"
    assert (
        main(
            [
                "-q",
                "predict",
                "--checkpoint",
                str(run_dir),
                "--precision",
                m["precision"],
                "--mesh",
                str(ds.samples[0].mesh),
                "--out",
                str(pred_dir),
            ]
        )
        == 0
    )
    segs = np.load(pred_dir / "segments.npy")
    gt = ds[0]["poses"]
    assert len(gt) > len(ds[0]["segments"]) * 3  # all resampled poses, not just segment poses
    expected = next(p["pcd"] for p in m["parts"] if p["name"] == name)
    assert part_pcd(segs.reshape(-1, 6), gt) == pytest.approx(expected, rel=1e-4)


def test_predict_writes_mm_in_the_parts_frame(run_dir, box_root, tmp_path):
    name = read_split(box_root, "boxes", "test")[0]
    mesh_path = box_root / "boxes" / name / f"{name}.obj"
    out = tmp_path / "pred"
    assert (
        main(
            [
                "-q",
                "predict",
                "--checkpoint",
                str(run_dir),
                "--mesh",
                str(mesh_path),
                "--out",
                str(out),
                "--join",
                "--format",
                "csv",
            ]
        )
        == 0
    )
    info = json.loads((out / "prediction.json").read_text())
    segs = np.load(out / "segments.npy")
    cfg = json.loads((run_dir / "config.json").read_text())
    norm = Normalization.from_dict(info["normalization"])
    verts = trimesh.load(mesh_path, process=False).vertices
    assert np.allclose(norm.center_mm, verts.mean(axis=0))  # the part's own vertex mean
    assert norm.scale_mm == pytest.approx(cfg["dataset_scale_mm"])  # the run's train scale
    assert info["k_star"] == segs.shape[0] and info["lambda_points"] == segs.shape[1]
    prog = read_trajectory(out / "trajectory.txt")
    assert prog.num_strokes == segs.shape[0]  # one stroke id per segment
    assert np.all(prog.stroke_lengths == segs.shape[1])
    mm = norm.poses_from_model(segs).reshape(-1, 6)
    assert np.allclose(prog.poses[:, :3], mm[:, :3], atol=1e-6)
    assert np.allclose(prog.poses[:, 3:], mm[:, 3:], atol=1e-6)
    assert np.allclose(norm.poses_to_model(prog.poses), segs.reshape(-1, 6), atol=1e-5)
    assert (out / "trajectory_joined.txt").is_file() and info["joined"]["tau"] == 0.15
    assert (out / "export" / "program.csv").is_file()


def test_predict_from_a_point_cloud_centres_on_the_cloud_mean(run_dir, tmp_path):
    rng = np.random.default_rng(0)
    cloud = rng.uniform(-300, 300, size=(900, 3)) + np.array([1000.0, 2000.0, -500.0])
    path = tmp_path / "cloud.npy"
    np.save(path, cloud)
    run = load_run(run_dir)
    pred = predict_cloud(run, path)
    assert pred.center_from == "cloud-mean"
    assert np.allclose(pred.normalization.center_mm, cloud.mean(axis=0))
    assert pred.segments.shape == (run.config.model.num_segments, 4, 6)
    assert np.allclose(np.linalg.norm(pred.segments_mm()[..., 3:], axis=-1), 1.0)


def test_predict_refuses_to_write_into_the_input_folder(run_dir, box_root):
    name = read_split(box_root, "boxes", "test")[0]
    mesh_path = box_root / "boxes" / name / f"{name}.obj"
    rc = main(
        [
            "-q",
            "predict",
            "--checkpoint",
            str(run_dir),
            "--mesh",
            str(mesh_path),
            "--out",
            str(mesh_path.parent / "out"),
        ]
    )
    assert rc == 2
