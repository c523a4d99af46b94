"""Measure ``paintnet plan`` against its targets on held-out synthetic parts (run by hand).

    python benchmarks/eval_plan.py --data DATA --runs RUNS --categories cuboids,windows \
        --parts 3 --out results.json

``RUNS/<category>`` is a run trained on ``DATA/<category>``. Per held-out part (test split):
the plan at the default 15 µm target (coverage of the paintable area, film CV, cycle time vs
the expert's spray time, beside the raster baseline), the plan with ``--target-film-um`` at the
expert's PC threshold (PC vs the expert), the plan without the sketch (completion only), and
PCD against the expert for the plan, the no-sketch plan and the raster. PCD rule: every program
(expert included) resampled uniformly in arc length to ``--pcd-poses`` poses over the whole
program, normalised with the run's normalisation (per-dataset scale, mesh-vertex-mean centre,
directions × 0.25), PCD ×10⁴ as :func:`paintnet.losses.pcd.part_pcd`. Expert timing: per pose
(4 ms, as the data); the sketch and the raster: constant 400 mm/s; the plan: per-stroke speeds.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np


def resample_program(program, n: int) -> np.ndarray:
    """``(≈n, 6)`` poses spread uniformly in arc length over all strokes."""
    from paintnet.postprocess.modifiers import resample_stroke

    total = float(program.stroke_path_lengths_mm().sum())
    out = []
    for s in program.strokes():
        length = float(np.linalg.norm(np.diff(s[:, :3], axis=0), axis=1).sum())
        if length <= 0:
            out.append(s[:1])
            continue
        out.append(resample_stroke(s, max(total / n, 1e-6)))
    return np.concatenate(out)


def pcd(program, expert, norm, n: int) -> float:
    from paintnet.losses.pcd import part_pcd

    a = norm.poses_to_model(resample_program(program, n))
    b = norm.poses_to_model(resample_program(expert, n))
    return part_pcd(a, b)


def _film_summary(final: dict) -> dict:
    """The film figures of a variant's ``final`` metrics that the tables compare."""
    return {k: final[k] for k in ("paintable_above_target_percent", "film_cv", "cycle_time_s")}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", required=True)
    ap.add_argument("--runs", required=True)
    ap.add_argument("--categories", default="cuboids,windows,shelves,containers")
    ap.add_argument("--parts", type=int, default=3)
    ap.add_argument("--pcd-poses", type=int, default=1000)
    ap.add_argument("--out", required=True)
    ap.add_argument("--no-sketch-runs", action="store_true", help="also plan without the sketch")
    ap.add_argument(
        "--retime-only-runs", action="store_true", help="also the sketch re-timed, no added pass"
    )
    ap.add_argument("--names", help="comma-separated sample names: only these test parts")
    args = ap.parse_args()

    from paintnet.io.layout import list_samples
    from paintnet.io.mesh import load_mesh
    from paintnet.io.trajectory import read_trajectory
    from paintnet.plan import PlanConfig, plan_part
    from paintnet.predict import load_run, normalization_for
    from paintnet.program import Timing
    from paintnet.sim import SprayParams

    rows = []
    for cat in args.categories.split(","):
        run_dir = Path(args.runs) / cat
        run = load_run(run_dir) if run_dir.exists() else None  # None: completion only
        samples = list_samples(args.data, cat, "test")
        if args.names:
            samples = [sp for sp in samples if sp.name in args.names.split(",")]
        for sp in samples[: args.parts]:
            mesh = load_mesh(sp.mesh)
            expert = read_trajectory(sp.trajectory)
            et = Timing.per_pose(0.004)
            if run is not None:
                norm = normalization_for(run.config, np.asarray(mesh.vertices))
            else:  # the per-dataset scale of a run is unknown: the part's own
                from paintnet.geometry.normalize import make_normalization

                norm = make_normalization(np.asarray(mesh.vertices), "per-mesh", None, 0.25)
            row = {"category": cat, "part": sp.name, "expert_spray_s": et.spray_time_s(expert)}
            t0 = time.perf_counter()
            cfg = PlanConfig(use_sketch=run is not None)
            res = plan_part(mesh, run, sp.name, cfg, SprayParams(), None, expert, et)
            row["seconds"] = time.perf_counter() - t0
            row["stage_seconds"] = res.seconds
            for key in ("sketch", "final", "raster"):
                m = res.metrics.get(key) or {}
                row[key] = {
                    k: m.get(k)
                    for k in (
                        "paintable_above_target_percent", "paintable_area_percent",
                        "area_above_target_percent", "pc_percent", "pc_threshold_um",
                        "film_cv", "mean_film_um", "max_film_um", "spray_time_s", "cycle_time_s",
                        "strokes",
                    )
                }  # fmt: skip
            row["stages"] = res.metrics["stages"]
            row["counts"] = res.info["strokes"]
            row["pcd_final"] = pcd(res.program, expert, norm, args.pcd_poses)
            row["pcd_raster"] = pcd(res.baseline, expert, norm, args.pcd_poses)
            row["model"] = str(run_dir) if run is not None else None
            row["pcd_sketch"] = (
                pcd(res.sketch, expert, norm, args.pcd_poses) if res.sketch.num_strokes else None
            )
            thr = res.metrics["final"]["pc_threshold_um"]
            cfg_pc = PlanConfig(baseline=False, use_sketch=run is not None)
            cfg_pc = replace(cfg_pc, complete=replace(cfg_pc.complete, target_film_um=thr))
            r2 = plan_part(mesh, run, sp.name, cfg_pc, SprayParams(), None, expert, et)
            m2 = r2.metrics["final"]
            row["at_pc_threshold"] = {
                "target_um": thr,
                "pc_percent": m2["pc_percent"],
                "paintable_above_target_percent": m2["paintable_above_target_percent"],
                "film_cv": m2["film_cv"],
                "cycle_time_s": m2["cycle_time_s"],
                "kept_from_sketch": r2.info["strokes"]["kept_from_sketch"],
                "added_passes": r2.info["strokes"]["added_passes"],
            }
            if args.no_sketch_runs and run is not None:
                r3 = plan_part(
                    mesh, None, sp.name, PlanConfig(use_sketch=False, baseline=False),
                    SprayParams(), None, expert, et,
                )  # fmt: skip
                row["no_sketch"] = {
                    **_film_summary(r3.metrics["final"]),
                    "pcd": pcd(r3.program, expert, norm, args.pcd_poses),
                }
            if args.retime_only_runs and run is not None:
                r4 = plan_part(
                    mesh, run, sp.name, PlanConfig(do_complete=False, baseline=False),
                    SprayParams(), None, expert, et,
                )  # fmt: skip
                row["retime_only"] = _film_summary(r4.metrics["final"])
            rows.append(row)
            f, r = row["final"], row["raster"]
            print(
                f"{cat} {sp.name}: plan {f['paintable_above_target_percent']:.2f} % "
                f"(raster {r['paintable_above_target_percent']:.2f}), CV {f['film_cv']:.3f} "
                f"({r['film_cv']:.3f}), cycle {f['cycle_time_s']:.1f} s (raster "
                f"{r['cycle_time_s']:.1f}, expert spray {row['expert_spray_s']:.1f}), PC@thr "
                f"{row['at_pc_threshold']['pc_percent']:.1f} % (CV "
                f"{row['at_pc_threshold']['film_cv']:.3f}, cycle "
                f"{row['at_pc_threshold']['cycle_time_s']:.1f} s), PCD {row['pcd_final']:.0f} "
                f"(raster {row['pcd_raster']:.0f}, sketch {row['pcd_sketch'] or 0:.0f}) "
                f"[{row['seconds']:.0f} s]",
                flush=True,
            )
            Path(args.out).write_text(json.dumps(rows, indent=1, default=float))


if __name__ == "__main__":
    main()
