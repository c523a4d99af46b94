"""Does the plan keep the program it is given? Issue 22's figures on held-out parts (by hand).

    python benchmarks/eval_sketch.py --data DATA --categories cuboids,windows --parts 3 \
        --sketch expert --out expert.json
    python benchmarks/eval_sketch.py --data DATA --runs RUNS --categories cuboids --parts 5 \
        --out learned.json

``--sketch expert``: each part's own expert program is the sketch (``paintnet plan --sketch
trajectory.txt``). Otherwise ``RUNS/<category>`` (or ``--model``: one model for every
category, e.g. the shipped ``default``) is a trained run and its joined, paced prediction is
the sketch (``paintnet plan --checkpoint``). Parts: the test split of
``DATA/<category>`` (then train, for small sets with ``--sketch expert``, where no model is
involved). Per part: PCD to the expert of the plan, the sketch and the raster baseline
(:func:`paintnet.plan.style.program_pcd`: L = 1000 by index, the part's own normalisation), the
plan's spray-time share on the sketch, strokes (plan, sketch, expert), the paintable area at
the target film and the film CV of the plan, the expert (per pose at the set's recorded
interval) and the raster (constant speed), and the plan's seconds. Default ``PlanConfig``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", required=True)
    ap.add_argument("--runs", help="RUNS/<category> is the model of each category")
    ap.add_argument("--model", help="one model for every category (a shipped name, run or file)")
    ap.add_argument("--sketch", choices=("expert", "model"), default="model")
    ap.add_argument("--categories", default="cuboids,windows,shelves,containers")
    ap.add_argument("--parts", type=int, default=3)
    ap.add_argument("--skip", type=int, default=0, help="skip the first N parts of the split")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()

    from paintnet.io.generated import recorded_dt_s_of_trajectory
    from paintnet.io.layout import list_samples
    from paintnet.io.mesh import load_mesh
    from paintnet.io.trajectory import read_trajectory
    from paintnet.plan import PlanConfig, plan_part
    from paintnet.plan.style import program_pcd, style_figures
    from paintnet.predict import load_run
    from paintnet.program import Timing
    from paintnet.sim import SprayParams, simulate_part

    rows = []
    for cat in args.categories.split(","):
        run = None
        if args.sketch == "model":
            if not (args.runs or args.model):
                raise SystemExit("--runs or --model is needed unless --sketch expert")
            run = load_run(args.model if args.model else Path(args.runs) / cat)
        samples = list_samples(args.data, cat, "test")
        if args.sketch == "expert":
            samples = samples + list_samples(args.data, cat, "train")
        for sp in samples[args.skip : args.skip + args.parts]:
            mesh = load_mesh(sp.mesh)
            expert = read_trajectory(sp.trajectory)
            rec = recorded_dt_s_of_trajectory(sp.trajectory)
            et = Timing.per_pose(rec[0] if rec else 0.004)
            t0 = time.perf_counter()
            res = plan_part(
                mesh, run, sp.name, PlanConfig(), SprayParams(), None, expert, et,
                sketch=expert if run is None else None, progress=lambda m: None,
            )  # fmt: skip
            seconds = time.perf_counter() - t0
            v = np.asarray(mesh.vertices)
            ex = simulate_part(res.surface, expert, None, SprayParams(), et).metrics
            f, r = res.metrics["final"], res.metrics.get("raster") or {}
            style = style_figures(res.program, res.timing, res.sketch, res.pose_from_sketch, v)
            row = {
                "category": cat,
                "part": sp.name,
                "pcd_plan": program_pcd(res.program, expert, v),
                "pcd_sketch": program_pcd(res.sketch, expert, v),
                "pcd_raster": program_pcd(res.baseline, expert, v) if res.baseline else None,
                "sketch_time_share": style["sketch_time_share"],
                "pcd_plan_to_sketch": style["pcd_to_sketch"],
                "strokes": {
                    "plan": res.program.num_strokes,
                    "sketch": res.sketch.num_strokes,
                    "expert": expert.num_strokes,
                },
                "area_at_target_percent": {
                    "plan": f["paintable_above_target_percent"],
                    "expert": ex["paintable_above_target_percent"],
                    "raster": r.get("paintable_above_target_percent"),
                },
                "film_cv": {
                    "plan": f["film_cv"],
                    "expert": ex["film_cv"],
                    "raster": r.get("film_cv"),
                },
                "cycle_s": {"plan": f["cycle_time_s"], "expert_spray": et.spray_time_s(expert)},
                "seconds": seconds,
            }
            rows.append(row)
            a, cv = row["area_at_target_percent"], row["film_cv"]
            print(
                f"{cat} {sp.name}: PCD plan {row['pcd_plan']:.1f} sketch {row['pcd_sketch']:.1f} "
                f"raster {row['pcd_raster'] or float('nan'):.1f}; share "
                f"{row['sketch_time_share']:.3f}; strokes {res.program.num_strokes} "
                f"(sketch {res.sketch.num_strokes}, expert {expert.num_strokes}); area "
                f"{a['plan']:.2f} % (expert {a['expert']:.2f}, raster {a['raster'] or 0:.2f}); CV "
                f"{cv['plan']:.3f} (expert {cv['expert']:.3f}, raster {cv['raster'] or 0:.3f}) "
                f"[{seconds:.0f} s]",
                flush=True,
            )
            Path(args.out).write_text(json.dumps(rows, indent=1, default=float))


if __name__ == "__main__":
    main()
