"""The experiments' only contact with the trainer, evaluator and predictor (library calls).

A :class:`~paintnet.experiments.runs.RunSpec` plus the budget becomes a
:class:`paintnet.train.config.TrainConfig` (:func:`train_config`); training, evaluation and
prediction then call the library functions in-process, with no subprocess per run, so that the
many small CPU runs of a study do not pay for interpreter start-up and imports each time.
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from paintnet.data.segments import k_star
from paintnet.geometry.normalize import Normalization

if TYPE_CHECKING:
    from paintnet.experiments.runner import Experiment
    from paintnet.experiments.runs import RunSpec

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Prediction:
    """One test part's predicted segments, normalised ``(S, λ, 6)``, and the normalisation."""

    name: str
    segments: np.ndarray
    normalization: Normalization


def pred_poses_for(spec: RunSpec) -> int | None:
    """The predicted-pose budget whose K* equals ``spec.num_segments`` (``None``: the default)."""
    if spec.num_segments is None or spec.kind != "segments":
        return None
    lam, ov, k = spec.lambda_points, spec.overlap, spec.num_segments
    poses = (k - 1) * (lam - ov) + lam if ov > 0 else k * lam
    assert k_star(poses, lam, ov) == k
    return poses


def train_config(exp: Experiment, spec: RunSpec, init: Path | None = None):  # noqa: ANN201
    """The :class:`TrainConfig` of ``spec`` under the experiment's budget."""
    from paintnet.train.config import build_config

    b = exp.budget
    over: dict[str, Any] = {
        "categories": tuple(exp.folder(c) for c in spec.categories),
        "pc_points": b.pc_points,
        "n_dense": max(4 * b.pc_points, 2048),
        "traj_points": spec.traj_points,
        "lambda_points": spec.lambda_points,
        "overlap": spec.overlap,
        "encoder": b.encoder,
        "hidden": tuple(b.hidden),
        "dropout": b.dropout,
        "precision": b.precision,
        "epochs": spec.epochs,
        "lr_step_size": max(1, round(spec.epochs / 3)),
        "batch_size": b.batch_size,
        "lr": b.lr,
        "alpha": 0.5 if spec.attraction else 0.0,
        "eval_every": max(1, min(100, spec.epochs // 4)),  # the authors validate every 100
        "seed": spec.seed,
        "device": exp.device,
        "num_threads": b.num_threads,
        "init_from": str(init) if init is not None else None,
        # Explicit, so that a preset gaining options never changes a budget's runs silently.
        "head_init": b.head_init if spec.kind == "segments" else "default",
    }
    if spec.kind == "multipath":
        over["kind"] = "multipath"
        over["num_strokes"] = int(spec.num_segments or b.multipath_strokes)
    else:
        over["pred_poses"] = pred_poses_for(spec)
    return build_config("paper-cuboids" if b.name == "paper" else "quick", **over)


def train(exp: Experiment, spec: RunSpec, data_root: Path, run_dir: Path,
          init: Path | None) -> None:
    """Train ``spec`` on ``data_root`` into ``run_dir``; a partial run (``last.pt``) is resumed."""
    from paintnet.train.checkpoint import LAST
    from paintnet.train.loop import train as train_run

    if (run_dir / LAST).is_file():
        log.info("resuming %s", run_dir.name)
        train_run(None, data_root, run_dir, resume=True)
        return
    train_run(train_config(exp, spec, init), data_root, run_dir)


def evaluate(exp: Experiment, spec: RunSpec, run_dir: Path, category: str,
             out_dir: Path) -> dict[str, Any]:
    """PCD and PC of ``run_dir`` on the test parts of ``category``; saves the predictions.

    PCD is :func:`paintnet.eval.pcd.batch_pcd` on the run's own preprocessing (the definition
    of ``paintnet evaluate``); PC executes every predicted segment as its own stroke in the open
    simulator against the expert program (:meth:`Experiment.coverage`).
    """
    import torch

    from paintnet.data.dataset import PaintNetDataset
    from paintnet.eval.pcd import batch_pcd
    from paintnet.predict import load_run
    from paintnet.runtime import autocast
    from paintnet.sim import segments_program
    from paintnet.train.data import load_samples

    run = load_run(run_dir, device=exp.device, precision=exp.budget.precision)
    cfg = run.config
    ds = PaintNetDataset(exp.data_root, [exp.folder(category)], "test", cfg.data,
                         cfg.dataset_scale_mm)
    n = len(ds) if exp.budget.max_test is None else min(len(ds), exp.budget.max_test)
    samples = load_samples(ds, list(range(n)), cfg.model)
    # PCD in the category's own per-dataset normalisation as well, so that models trained with
    # another scale (joint, fine-tuned) are compared on one ruler: positions scale by s_run/s_ref.
    ratio = (cfg.dataset_scale_mm / exp.category_scale_mm(category)
             if cfg.data.normalization == "per-dataset" and cfg.dataset_scale_mm else 1.0)
    parts: list[dict[str, Any]] = []
    preds: list[Prediction] = []
    with torch.no_grad():
        for s in range(0, n, 16):
            idx = list(range(s, min(n, s + 16)))
            batch = samples.batch(idx, run.device)
            with autocast(run.device, run.precision):
                out = run.model(batch["points"], groups=batch["groups"])
            pcd = batch_pcd(out, batch["poses"], batch["num_poses"]).cpu().tolist()
            xyz = torch.tensor([ratio] * 3 + [1.0] * 3)
            pcd_c = batch_pcd(out.float() * xyz, batch["poses"] * xyz,
                              batch["num_poses"]).cpu().tolist()
            arr = out.float().cpu().numpy()
            for j, i in enumerate(idx):
                item = samples.items[i]
                norm = Normalization.from_dict(item["normalization"])
                preds.append(Prediction(item["name"], arr[j], norm))
                program = segments_program(norm.poses_from_model(arr[j].astype(np.float64)))
                parts.append({"name": item["name"], "pcd": float(pcd[j]),
                              "pcd_common": float(pcd_c[j]),
                              "pc_percent": exp.coverage(category, item["name"], program)})
    _save_predictions(out_dir / "segments.npz", preds)
    return {
        "pcd": float(np.mean([p["pcd"] for p in parts])) if parts else None,
        "pcd_common": float(np.mean([p["pcd_common"] for p in parts])) if parts else None,
        "pc_percent": float(np.mean([p["pc_percent"] for p in parts])) if parts else None,
        "common_scale_mm": cfg.dataset_scale_mm / ratio if cfg.dataset_scale_mm else None,
        "parts": parts, "checkpoint": run.checkpoint, "epoch": run.epoch,
        "dataset_scale_mm": cfg.dataset_scale_mm, "k_star": cfg.model.output_shape[0],
        "poses_per_item": cfg.model.output_shape[1], "train_parts": _train_parts(run_dir),
    }


def _train_parts(run_dir: Path) -> int | None:
    path = run_dir / "splits.json"
    if not path.is_file():
        return None
    return len(json.loads(path.read_text(encoding="utf-8"))["train"])


def _save_predictions(path: Path, preds: list[Prediction]) -> None:
    from paintnet.io.atomic import atomic_open

    path.parent.mkdir(parents=True, exist_ok=True)
    meta = json.dumps([{"name": p.name, "norm": p.normalization.to_dict()} for p in preds])
    with atomic_open(path, "wb") as f:
        np.savez(f, meta=np.asarray(meta), **{f"seg_{i}": p.segments for i, p in enumerate(preds)})


def load_predictions(path: Path) -> list[Prediction]:
    """The predictions :func:`evaluate` saved."""
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(str(z["meta"]))
        return [Prediction(m["name"], z[f"seg_{i}"], Normalization.from_dict(m["norm"]))
                for i, m in enumerate(meta)]
