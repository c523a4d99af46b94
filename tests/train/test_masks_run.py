"""A ``--kind masks`` run end to end: the trainer logs the mask terms, ``predict --join masks``
writes strokes, ``evaluate --strokes`` counts them against the expert's."""

from __future__ import annotations

import json

import numpy as np
import pytest

from paintnet.cli import main
from paintnet.errors import InputError
from paintnet.eval.strokes import path_agreement, stroke_counts, summarize_counts
from paintnet.io.trajectory import read_trajectory
from paintnet.predict import joined_program, load_run, predict_mesh


@pytest.fixture(scope="module")
def masks_run(box_root, tmp_path_factory):
    run = tmp_path_factory.mktemp("masks") / "run"
    argv = ["-q", "train", "--data", str(box_root), "--category", "boxes", "--preset", "tiny"]
    argv += ["--kind", "masks", "--epochs", "2", "--precision", "fp32", "--no-progress"]
    assert main([*argv, "--out", str(run)]) == 0
    return run


def _mesh(box_root):
    name = json.loads((box_root / "boxes" / "test_split.json").read_text())[0]
    return box_root / "boxes" / name / f"{name}.obj"


def test_trainer_logs_the_mask_terms(masks_run):
    header = (masks_run / "log.csv").read_text().splitlines()[0].split(",")
    assert {"train_mask", "train_conf", "train_y2s", "train_b2e", "val_pcd"} <= set(header)
    cfg = json.loads((masks_run / "config.json").read_text())
    assert cfg["model"]["kind"] == "masks" and cfg["model"]["num_paths"] == 8


def test_predict_join_masks_writes_strokes(masks_run, box_root, tmp_path):
    out = tmp_path / "pred"
    argv = ["-q", "predict", "--checkpoint", str(masks_run), "--mesh", str(_mesh(box_root))]
    assert main([*argv, "--out", str(out), "--join", "masks"]) == 0
    info = json.loads((out / "prediction.json").read_text())
    joined = read_trajectory(out / "trajectory_joined.txt")
    assert info["joined"]["method"] == "masks"
    assert info["joined"]["strokes"] == joined.num_strokes >= 1
    logits = np.load(out / "mask_logits.npy")
    assert logits.shape == (info["k_star"], 8) and len(info["path_confidence"]) == 8
    # every predicted segment ends up in a stroke: K* segments of λ poses, overlaps shared
    assert joined.num_poses >= info["k_star"] * (info["lambda_points"] - 1)
    # plain --join on a masks run joins by masks, --join tau by concatenation
    assert main([*argv, "--out", str(tmp_path / "auto"), "--join"]) == 0
    auto = json.loads((tmp_path / "auto" / "prediction.json").read_text())
    assert auto["joined"]["method"] == "masks"
    assert main([*argv, "--out", str(tmp_path / "tau"), "--join", "tau"]) == 0
    tau = json.loads((tmp_path / "tau" / "prediction.json").read_text())
    assert tau["joined"]["method"] == "tau" and tau["joined"]["tau"] == 0.15


def test_masks_need_a_masks_run(masks_run, box_root, tmp_path):
    run = load_run(masks_run)
    pred = predict_mesh(run, _mesh(box_root))
    pred.mask_logits = None
    with pytest.raises(InputError):
        joined_program(pred, run, 0.15, "masks")


def test_stroke_counts_per_part_and_summary(masks_run, box_root, tmp_path):
    counts = stroke_counts(load_run(masks_run), box_root, ["boxes"], "test")
    assert [p["expert"] for p in counts["parts"]] == [2, 2]  # the boxes' programs
    assert set(counts["summary"]) == {"tau", "masks"}
    assert all(0.0 <= p["path_agreement"] <= 1.0 for p in counts["parts"])
    out = tmp_path / "eval"
    argv = ["-q", "evaluate", "--checkpoint", str(masks_run), "--data", str(box_root)]
    assert main([*argv, "--out", str(out), "--no-coverage", "--strokes"]) == 0
    saved = json.loads((out / "strokes.json").read_text())
    assert saved["parts"] == counts["parts"]


def test_summary_of_counts():
    s = summarize_counts([6, 6, 6, 6], [6, 7, 4, 6])
    assert s["exact_share"] == 0.5
    assert s["mean_abs_error"] == pytest.approx(0.75)
    assert s["mean_signed_error"] == pytest.approx(-0.25)


def test_path_agreement_is_one_for_the_expert_strokes_under_any_labels():
    rng = np.random.default_rng(0)
    gt = rng.normal(size=(12, 4, 6))
    stroke = np.repeat([3, 5, 9], 4)
    pred = gt + 1e-3
    assert path_agreement(pred, np.repeat([2, 0, 1], 4), gt, stroke) == 1.0
    wrong = np.repeat([0, 1, 2], 4)
    wrong[:2] = 1  # two segments of the first stroke in the second path
    assert path_agreement(pred, wrong, gt, stroke) == pytest.approx(10 / 12)
