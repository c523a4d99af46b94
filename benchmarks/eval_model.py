"""A trained model's card figures on held-out parts, per category (run by hand; docs/MODELS.md).

    python benchmarks/eval_model.py --model default --data HELDOUT \
        --categories cuboids,windows,shelves,containers,mixed --parts 10 --out card.json

``--model``: a shipped model's name, a run folder or a checkpoint file. Parts: the first
``--parts`` of each category's test split, then its train split (a held-out set generated with a
seed the model never saw, so both splits are unseen). Per part, the program ``paintnet predict
--join`` writes (τ-joined, area-paced, the run's per-pose timing), simulated alone (no
completion):

- PCD ×10⁴ at the run's L (``traj_points`` time-uniform expert poses), in two normalisations:
  the run's own (per-dataset scale of its training set, as ``paintnet evaluate``), and the
  category's (the largest vertex distance over this category's parts here), so a model trained
  on several categories at one scale is compared with per-category models fairly;
- PC against the expert (per-pose timing: the expert at its dataset's recorded interval), the share of the
  part's area and of its paintable area at or above the target film, the joined strokes.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", default="default")
    ap.add_argument("--data", required=True)
    ap.add_argument("--categories", default="cuboids,windows,shelves,containers")
    ap.add_argument("--parts", type=int, default=10)
    ap.add_argument("--tau", type=float, default=0.15)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()

    from paintnet.data.dataset import PaintNetDataset
    from paintnet.geometry.normalize import make_normalization, per_dataset_scale_mm
    from paintnet.io.generated import recorded_dt_s_of_trajectory
    from paintnet.io.layout import list_samples
    from paintnet.io.mesh import load_mesh
    from paintnet.io.trajectory import read_trajectory
    from paintnet.losses.pcd import part_pcd
    from paintnet.model.runs import load_run
    from paintnet.predict import (
        joined_program,
        pace_surface,
        predict_loaded_mesh,
        prediction_timing,
    )
    from paintnet.program import Timing
    from paintnet.sim import SprayParams, simulate_part

    run = load_run(args.model)
    cfg = run.config
    params = SprayParams()
    rows, summary = [], {}
    for cat in args.categories.split(","):
        samples = list_samples(args.data, cat, "test") + list_samples(args.data, cat, "train")
        samples = samples[: args.parts]
        meshes = {sp.name: load_mesh(sp.mesh, check_scale=False) for sp in samples}
        scale = per_dataset_scale_mm([m.vertices for m in meshes.values()])
        names = [sp.name for sp in samples]
        items = {}
        for split in ("test", "train"):
            split_names = {s.name for s in list_samples(args.data, cat, split)} & set(names)
            if split_names:
                ds = PaintNetDataset(
                    args.data, cat, split, cfg.data, cfg.dataset_scale_mm, names=sorted(split_names)
                )
                items |= {ds.samples[i].name: ds[i] for i in range(len(ds))}
        cat_rows = []
        for sp in samples:
            t0 = time.perf_counter()
            mesh, item = meshes[sp.name], items[sp.name]
            pred = predict_loaded_mesh(run, mesh, sp.name)
            joined = joined_program(pred, run, args.tau, pace=pace_surface(mesh))
            expert = read_trajectory(sp.trajectory)
            recorded = recorded_dt_s_of_trajectory(sp.trajectory)
            expert_dt = recorded[0] if recorded else cfg.data.dt_s
            sim = simulate_part(
                mesh,
                joined,
                expert,
                params,
                prediction_timing(pred, run).timing,
                Timing.per_pose(expert_dt),
            ).metrics
            gt_mm = pred.normalization.poses_from_model(np.asarray(item["poses"], np.float64))
            own = make_normalization(mesh.vertices, "per-dataset", scale, cfg.data.weight_orient)
            seg_mm = pred.segments_mm().reshape(-1, 6)
            row = {
                "category": cat,
                "name": sp.name,
                "pcd_run": part_pcd(pred.segments.reshape(-1, 6), item["poses"]),
                "pcd_category": part_pcd(own.poses_to_model(seg_mm), own.poses_to_model(gt_mm)),
                "pc_joined_percent": sim["pc_percent"],
                "area_at_target_percent": sim["area_above_target_percent"],
                "paintable_at_target_percent": sim["paintable_above_target_percent"],
                "joined_strokes": joined.num_strokes,
                "expert_strokes": expert.num_strokes,
                "seconds": time.perf_counter() - t0,
            }
            cat_rows.append(row)
            print(
                f"{cat} {sp.name}: PCD {row['pcd_run']:.1f} (category scale "
                f"{row['pcd_category']:.1f}), PC {row['pc_joined_percent']:.1f} %, at target "
                f"{row['area_at_target_percent']:.1f} % of the area, {row['joined_strokes']} "
                f"strokes (expert {row['expert_strokes']}) [{row['seconds']:.1f} s]",
                flush=True,
            )
        rows += cat_rows
        keys = ("pcd_run", "pcd_category", "pc_joined_percent", "area_at_target_percent",
                "paintable_at_target_percent")  # fmt: skip
        summary[cat] = {
            "parts": len(cat_rows),
            "category_scale_mm": scale,
            **{k: float(np.mean([r[k] for r in cat_rows])) for k in keys},
        }
    result = {
        "model": args.model,
        "checkpoint": run.checkpoint,
        "run_scale_mm": cfg.dataset_scale_mm,
        "traj_points": cfg.data.traj_points,
        "data": str(args.data),
        "summary": summary,
        "parts": rows,
    }
    Path(args.out).write_text(json.dumps(result, indent=1))
    print(
        "| category | parts | PCD (run scale) | PCD (category scale) | PC joined % | at target % |"
    )
    print("|---|---|---|---|---|---|")
    for cat, s in summary.items():
        print(
            f"| {cat} | {s['parts']} | {s['pcd_run']:.1f} | {s['pcd_category']:.1f} | "
            f"{s['pc_joined_percent']:.1f} | {s['area_at_target_percent']:.1f} |"
        )


if __name__ == "__main__":
    main()
