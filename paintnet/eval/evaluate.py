"""Evaluate a trained run on a dataset split: per-part and mean PCD, and paint coverage (PC).

The parts are preprocessed with the *run's* config and per-dataset scale (computed on its train
split), never with statistics of the evaluated split, and go through
:func:`paintnet.predict.infer_batches`, the inference path validation uses. PC comes from a
``coverage`` callable; :func:`simulated_coverage` is the open simulator's (:mod:`paintnet.sim`):
the predicted segments are each executed as their own stroke and compared with the full expert
program (paper §IV); film deposition is additive, so the paper's random execution order does not
change the result. The simulator is an approximation of the authors' proprietary one, so PC
values are not comparable with the paper's.

Outputs: ``DIR/metrics.json`` — ``{"mean": {"pcd", "pc_percent"}, "parts": [{"name", "category",
"pcd", "pc_percent"}], ...}`` — and ``DIR/metrics.md`` (a Markdown table).
"""

from __future__ import annotations

import json
import logging
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from paintnet.data.dataset import PaintNetDataset
from paintnet.geometry.normalize import Normalization
from paintnet.io.atomic import atomic_write_text
from paintnet.io.layout import SamplePaths
from paintnet.model.samples import load_samples
from paintnet.predict import INFER_BATCH, LoadedRun, infer_batches, load_run
from paintnet.program import Program

log = logging.getLogger(__name__)

Coverage = Callable[[SamplePaths, Program], float | None]
"""PC (%) of a program (mm) on one dataset sample relative to its expert program, or None."""


def simulated_coverage(params: Any = None) -> Coverage:
    """The open simulator's PC, with ``params`` (default :class:`paintnet.sim.SprayParams`)."""
    from paintnet.io.mesh import load_mesh
    from paintnet.io.trajectory import read_trajectory
    from paintnet.sim import SprayParams, evaluate_coverage

    spray = params if params is not None else SprayParams()

    def coverage(sample: SamplePaths, program: Program) -> float | None:
        mesh = load_mesh(sample.mesh, check_scale=False)
        metrics = evaluate_coverage(mesh, program, read_trajectory(sample.trajectory), spray)
        pc = metrics.get("pc_percent")
        return None if pc is None or math.isnan(pc) else float(pc)

    return coverage


def evaluate_run(
    checkpoint: str | Path,
    data_root: str | Path,
    categories: list[str] | None = None,
    split: str = "test",
    coverage: Coverage | None = None,
    max_parts: int | None = None,
    device: str = "cpu",
    precision: str = "auto",
    batch_size: int = INFER_BATCH,
    run: LoadedRun | None = None,
) -> dict[str, Any]:
    """PCD per part of ``split``, and PC where a ``coverage`` callable is given.

    ``categories`` defaults to the run's own. Each part's predicted segments are scored by
    ``coverage`` as a program of one stroke per segment, in mm.
    """
    from paintnet.sim import segments_program

    run = run or load_run(checkpoint, device, precision)
    cfg = run.config
    cats = list(categories) if categories else list(cfg.categories)
    ds = PaintNetDataset(data_root, cats, split, cfg.data, cfg.dataset_scale_mm)
    n = len(ds) if max_parts is None else min(len(ds), max_parts)
    samples = load_samples(ds, list(range(n)), cfg.model)
    parts: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    for out in infer_batches(run.model, samples, run.device, run.precision, batch_size):
        pred_np = out.output.cpu().numpy()
        for j, i in enumerate(out.indices):
            item = samples.items[i]
            row: dict[str, Any] = {
                "name": item["name"],
                "category": item["category"],
                "pcd": float(out.pcd[j]),
                "pc_percent": None,
                "num_gt_poses": int(out.batch["num_poses"][j]),
            }
            if coverage is not None:
                norm = Normalization.from_dict(item["normalization"])
                program = segments_program(norm.poses_from_model(pred_np[j]))
                row["pc_percent"] = coverage(ds.samples[i], program)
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
        "pc_source": "paintnet.sim (open approximation)" if coverage is not None else None,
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
