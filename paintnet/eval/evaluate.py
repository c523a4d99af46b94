"""Evaluate a trained run on a dataset split: per-part and mean PCD, and paint coverage (PC).

The parts are preprocessed with the *run's* config and per-dataset scale (computed on its train
split), never with statistics of the evaluated split. PC comes from the open simulator
(:mod:`paintnet.sim`): the predicted segments are each executed as their own stroke and compared
with the full expert program (paper §IV); film deposition is additive, so the paper's random
execution order does not change the result. The simulator is an approximation of the authors'
proprietary one, so PC values are not comparable with the paper's.

Outputs: ``DIR/metrics.json`` — ``{"mean": {"pcd", "pc_percent"}, "parts": [{"name", "category",
"pcd", "pc_percent"}], ...}`` — and ``DIR/metrics.md`` (a Markdown table).
"""

from __future__ import annotations

import importlib.util
import json
import logging
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from paintnet.data.dataset import PaintNetDataset
from paintnet.eval.pcd import batch_pcd
from paintnet.geometry.normalize import Normalization
from paintnet.io.atomic import atomic_write_text
from paintnet.predict import LoadedRun, load_run
from paintnet.runtime import autocast
from paintnet.train.data import load_samples

log = logging.getLogger(__name__)


def simulator_available() -> bool:
    return importlib.util.find_spec("paintnet.sim") is not None


def _coverage(sp: Any, segments_mm: np.ndarray, params: Any) -> float:
    from paintnet.io.mesh import load_mesh
    from paintnet.io.trajectory import read_trajectory
    from paintnet.sim import evaluate_coverage, segments_program

    mesh = load_mesh(sp.mesh, check_scale=False)
    reference = read_trajectory(sp.trajectory)
    metrics = evaluate_coverage(mesh, segments_program(segments_mm), reference, params)
    pc = metrics.get("pc_percent")
    return math.nan if pc is None else float(pc)


def evaluate_run(
    checkpoint: str | Path,
    data_root: str | Path,
    categories: list[str] | None = None,
    split: str = "test",
    coverage: bool | None = None,
    max_parts: int | None = None,
    device: str = "cpu",
    precision: str = "auto",
    batch_size: int = 16,
    run: LoadedRun | None = None,
) -> dict[str, Any]:
    """PCD (and PC when ``coverage`` and the simulator is there) per part of ``split``.

    ``categories`` defaults to the run's own; ``coverage=None`` means "if the simulator exists".
    """
    run = run or load_run(checkpoint, device, precision)
    cfg = run.config
    cats = list(categories) if categories else list(cfg.categories)
    ds = PaintNetDataset(data_root, cats, split, cfg.data, cfg.dataset_scale_mm)
    n = len(ds) if max_parts is None else min(len(ds), max_parts)
    samples = load_samples(ds, list(range(n)), cfg.model)
    want_pc = simulator_available() if coverage is None else bool(coverage)
    params = None
    if want_pc:
        from paintnet.sim import SprayParams

        params = SprayParams()
    parts: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    with torch.no_grad():
        for s in range(0, n, batch_size):
            idx = list(range(s, min(n, s + batch_size)))
            batch = samples.batch(idx, run.device)
            with autocast(run.device, run.precision):
                pred = run.model(batch["points"], groups=batch["groups"])
            pcd = batch_pcd(pred, batch["poses"], batch["num_poses"]).cpu().tolist()
            pred_np = pred.float().cpu().numpy()
            for j, i in enumerate(idx):
                item = samples.items[i]
                row: dict[str, Any] = {
                    "name": item["name"],
                    "category": item["category"],
                    "pcd": float(pcd[j]),
                    "pc_percent": None,
                    "num_gt_poses": int(batch["num_poses"][j]),
                }
                if want_pc:
                    norm = Normalization.from_dict(item["normalization"])
                    pc = _coverage(ds.samples[i], norm.poses_from_model(pred_np[j]), params)
                    row["pc_percent"] = None if math.isnan(pc) else pc
                parts.append(row)
    pcds = [p["pcd"] for p in parts]
    pcs = [p["pc_percent"] for p in parts if p["pc_percent"] is not None]
    items, per_item = cfg.model.output_shape
    return {
        "run": run.run_dir,
        "checkpoint": run.checkpoint,
        "epoch": run.epoch,
        "split": split,
        "categories": cats,
        "kind": cfg.model.kind,
        "k_star": items,
        "lambda_points": per_item,
        "dataset_scale_mm": cfg.dataset_scale_mm,
        "precision": run.precision,
        "pcd_definition": "1e4 x pose-wise Chamfer, normalised 6-D space, vs all resampled GT poses",
        "pc_source": "paintnet.sim (open approximation)" if want_pc else None,
        "seconds": time.perf_counter() - t0,
        "mean": {
            "pcd": float(np.mean(pcds)) if pcds else None,
            "pc_percent": float(np.mean(pcs)) if pcs else None,
        },
        "parts": parts,
    }


def _fmt(v: Any, digits: int = 2) -> str:
    return "—" if v is None else f"{v:.{digits}f}"


def metrics_markdown(metrics: dict[str, Any]) -> str:
    """A Markdown table: one row per part, then the mean."""
    lines = [
        f"# Evaluation of `{metrics['run']}` on {'+'.join(metrics['categories'])} / {metrics['split']}",
        "",
        f"Checkpoint `{Path(metrics['checkpoint']).name}` (epoch {metrics['epoch']}), "
        f"{metrics['kind']} K*={metrics['k_star']} λ={metrics['lambda_points']}. "
        "PCD ×10⁴ in the normalised space against all resampled GT poses; "
        "PC from the open simulator (not comparable with the paper's).",
        "",
        "| part | category | PCD | PC % |",
        "|---|---|---:|---:|",
    ]
    for p in metrics["parts"]:
        lines.append(
            f"| {p['name']} | {p['category']} | {_fmt(p['pcd'])} | {_fmt(p['pc_percent'])} |"
        )
    m = metrics["mean"]
    lines.append(
        f"| **mean** ({len(metrics['parts'])} parts) | | **{_fmt(m['pcd'])}** | **{_fmt(m['pc_percent'])}** |"
    )
    return "\n".join(lines) + "\n"


def write_metrics(out_dir: str | Path, metrics: dict[str, Any]) -> list[Path]:
    """Write ``metrics.json`` and ``metrics.md`` atomically into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    js, md = out / "metrics.json", out / "metrics.md"
    atomic_write_text(js, json.dumps(metrics, indent=2) + "\n")
    atomic_write_text(md, metrics_markdown(metrics))
    return [js, md]
