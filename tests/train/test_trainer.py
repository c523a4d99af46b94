"""The trainer on a tiny generated dataset: exact resume, run folder contents, 2-process DDP."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import torch

from paintnet.train.checkpoint import load_checkpoint
from paintnet.train.config import TrainConfig, build_config
from paintnet.train.loop import resume, train

REPO = Path(__file__).resolve().parents[2]


def _tiny(**kw):
    values = {"categories": "boxes", "epochs": 4, "eval_every": 1, "precision": "fp32", **kw}
    return build_config("tiny", **values)


def test_resume_reproduces_the_uninterrupted_run(box_root, tmp_path):
    straight = tmp_path / "straight"
    train(_tiny(epochs=3), box_root, straight)
    split = tmp_path / "split"
    train(_tiny(epochs=1), box_root, split)
    summary = resume(split, epochs=3)
    assert summary["epochs"] == 3
    a = load_checkpoint(straight / "last.pt")
    b = load_checkpoint(split / "last.pt")
    assert a["epoch"] == b["epoch"] == 3 and a["step"] == b["step"]
    for k in a["model"]:
        assert torch.equal(a["model"][k], b["model"][k]), k
    assert a["scheduler"] == b["scheduler"]
    rows = (split / "log.csv").read_text().splitlines()
    assert len(rows) == 4  # header + 3 epochs, no duplicates after the resume


def test_run_folder_holds_plain_json_config_and_train_scale(box_root, tmp_path):
    run = tmp_path / "run"
    train(_tiny(epochs=2), box_root, run)
    cfg = TrainConfig.from_dict(json.loads((run / "config.json").read_text()))
    assert cfg.dataset_scale_mm is not None and cfg.dataset_scale_mm > 0
    best = load_checkpoint(run / "best.pt")
    assert TrainConfig.from_dict(best["config"]) == cfg
    header = (run / "log.csv").read_text().splitlines()[0].split(",")
    assert {"epoch", "train_loss", "train_y2s", "train_b2e", "val_pcd", "lr"} <= set(header)
    assert json.loads((run / "summary.json").read_text())["best_epoch"] in (1, 2)


def test_two_process_ddp_on_cpu(box_root, tmp_path):
    """``torchrun --nproc_per_node 2 -m paintnet train``: two gloo processes, one run."""
    run = tmp_path / "ddp"
    env = {**os.environ, "OMP_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1", "PYTHONPATH": str(REPO)}
    cmd = [
        sys.executable,
        "-m",
        "torch.distributed.run",
        "--nproc_per_node",
        "2",
        "--master_port",
        str(_free_port()),
        "-m",
        "paintnet",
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
        "--batch-size",
        "4",
        "--precision",
        "fp32",
        "--no-progress",
        "--out",
        str(run),
    ]
    res = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120, cwd=REPO)
    assert res.returncode == 0, res.stderr[-3000:]
    summary = json.loads((run / "summary.json").read_text())
    assert summary["world_size"] == 2
    assert summary["steps"] == 2  # 7 train samples: 3 per rank, batch 2 per rank, 1 step/epoch
    assert load_checkpoint(run / "last.pt")["epoch"] == 2


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_baselines_train_through_the_same_trainer(box_root, tmp_path):
    """Point-wise (λ = 1, no attraction term) and multi-path regression runs train and validate."""
    for name, kw in {
        "pointwise": {"lambda_points": 1},
        "multipath": {"kind": "multipath", "num_strokes": 3},
    }.items():
        summary = train(_tiny(epochs=1, **kw), box_root, tmp_path / name)
        assert summary["best_epoch"] == 1 and summary["best_val_pcd"] > 0
    cfg = TrainConfig.from_dict(json.loads((tmp_path / "multipath" / "config.json").read_text()))
    assert cfg.model.output_shape == (3, 120 // 3)


def test_fine_tuning_from_a_run_with_a_train_fraction(box_root, tmp_path):
    from paintnet.model.build import build_model
    from paintnet.train.loop import _init_weights

    src = tmp_path / "src"
    train(_tiny(epochs=1), box_root, src)
    cfg = _tiny(epochs=1, init_from=str(src), train_fraction=0.5)
    model = build_model(cfg.model, seed=123)
    _init_weights(model, cfg)
    best = load_checkpoint(src)["model"]
    assert all(torch.equal(v, best[k]) for k, v in model.state_dict().items())
    summary = train(cfg, box_root, tmp_path / "ft")
    assert summary["train_samples"] == 4  # round(0.5 * 7): 8 train minus 1 validation
    src_scale = json.loads((src / "config.json").read_text())["dataset_scale_mm"]
    assert summary["dataset_scale_mm"] == src_scale
