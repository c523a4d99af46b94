"""Stroke counts: does the joined prediction have as many strokes as the expert's program?

A program with the expert's stroke count is the first sign that segments were grouped into the
expert's passes rather than into fragments. For every part of a split this counts the expert's
strokes (in its ``trajectory.txt``), the strokes of τ-concatenation (paper §IV-C,
:func:`paintnet.postprocess.join_segments`) and, for ``kind="masks"`` runs, the strokes of the
path masks (:func:`paintnet.postprocess.masks.join_by_masks`) — both from the *same* predicted
segments, so the comparison isolates the joining. Summary per method: the share of parts with
exactly the expert's count, the mean absolute and the mean signed error (predicted − expert);
for masks also the mean :func:`path_agreement` (are the segments in the right strokes?).
"""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any

import numpy as np

from paintnet.data.dataset import PaintNetDataset
from paintnet.model.runs import LoadedRun
from paintnet.predict import predict_normalized_paths

log = logging.getLogger(__name__)


def path_agreement(
    segments: np.ndarray, labels: np.ndarray, gt_segments: np.ndarray, gt_stroke: np.ndarray
) -> float:
    """Share of predicted segments whose path is the expert stroke of their nearest GT segment,
    under the one-to-one pairing of paths and strokes that agrees most (Hungarian).

    The stroke count alone could be right with the wrong segments in each stroke; this is the
    check that the paths *are* the expert's strokes (1.0: every segment in the right one).
    """
    from scipy.optimize import linear_sum_assignment

    if len(segments) == 0 or len(gt_segments) == 0:
        return float("nan")
    x = np.asarray(segments, dtype=np.float64).reshape(len(segments), -1)
    y = np.asarray(gt_segments, dtype=np.float64).reshape(len(gt_segments), -1)
    d = (x * x).sum(1)[:, None] + (y * y).sum(1)[None, :] - 2.0 * x @ y.T
    _, target = np.unique(np.asarray(gt_stroke)[np.argmin(d, axis=1)], return_inverse=True)
    table = np.zeros((int(labels.max()) + 1, int(target.max()) + 1))
    np.add.at(table, (labels, target), 1.0)
    rows, cols = linear_sum_assignment(-table)
    return float(table[rows, cols].sum() / len(segments))


def summarize_counts(expert: list[int], predicted: list[int]) -> dict[str, float]:
    """``exact_share``, ``mean_abs_error``, ``mean_signed_error`` and ``mean_strokes``."""
    e = np.asarray(expert, dtype=np.float64)
    p = np.asarray(predicted, dtype=np.float64)
    if len(e) == 0:
        return {"exact_share": float("nan"), "mean_abs_error": float("nan")}
    return {
        "exact_share": float(np.mean(p == e)),
        "mean_abs_error": float(np.mean(np.abs(p - e))),
        "mean_signed_error": float(np.mean(p - e)),
        "mean_strokes": float(np.mean(p)),
    }


def stroke_counts(
    run: LoadedRun,
    data_root: str | Path,
    categories: list[str] | None = None,
    split: str = "test",
    tau: float | None = None,
    threshold: float | None = None,
    max_parts: int | None = None,
    batch_size: int = 16,
) -> dict[str, Any]:
    """Per-part and summary stroke counts of a loaded run (:func:`paintnet.model.runs.load_run`)."""
    from paintnet.io.trajectory import read_trajectory
    from paintnet.postprocess import DEFAULT_TAU, join_segments
    from paintnet.postprocess.masks import DEFAULT_CONFIDENCE, assign_paths, join_by_masks

    tau = DEFAULT_TAU if tau is None else float(tau)
    threshold = DEFAULT_CONFIDENCE if threshold is None else float(threshold)
    cfg = run.config
    cats = list(categories) if categories else list(cfg.categories)
    ds = PaintNetDataset(data_root, cats, split, cfg.data, cfg.dataset_scale_mm)
    n = len(ds) if max_parts is None else min(len(ds), max_parts)
    wo, overlap = cfg.data.weight_orient, cfg.data.overlap
    parts: list[dict[str, Any]] = []
    for s in range(0, n, batch_size):
        idx = list(range(s, min(n, s + batch_size)))
        segments, logits, conf = predict_normalized_paths(
            run, np.stack([ds[i]["points"] for i in idx])
        )
        for j, i in enumerate(idx):
            sp = ds.samples[i]
            segs = segments[j].astype(np.float64)
            row = {
                "name": sp.name,
                "category": sp.category,
                "expert": int(read_trajectory(sp.trajectory).num_strokes),
                "tau": len(join_segments(segs, tau, wo, overlap)),
            }
            if logits is not None and conf is not None:
                row["masks"] = len(join_by_masks(segs, logits[j], conf[j], wo, overlap, threshold))
                labels = assign_paths(logits[j], conf[j], threshold)
                item = ds[i]
                row["path_agreement"] = path_agreement(
                    segs, labels, item["segments"], item["segment_stroke"]
                )
            parts.append(row)
    methods = ["tau", "masks"] if cfg.model.kind == "masks" else ["tau"]
    expert = [p["expert"] for p in parts]
    summary = {m: summarize_counts(expert, [p[m] for p in parts]) for m in methods}
    if "masks" in summary:
        summary["masks"]["mean_path_agreement"] = float(
            np.nanmean([p["path_agreement"] for p in parts]) if parts else float("nan")
        )
    return {
        "split": split,
        "parts": parts,
        "tau": tau,
        "confidence_threshold": threshold,
        "summary": summary,
    }


def write_stroke_counts(out_dir: str | Path, counts: dict[str, Any]) -> Path:
    """``DIR/strokes.json`` (atomic); returns its path."""
    from paintnet.io.atomic import atomic_write_text

    path = Path(out_dir) / "strokes.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(counts, indent=2, sort_keys=True) + "\n")
    return path
