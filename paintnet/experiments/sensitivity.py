"""``lambda`` (paper §V-F, Fig. 8): PCD against λ and overlap at a fixed number of predicted poses.

On one category (cuboids in the paper), a model is trained for every (λ, overlap) pair of the
budget's grid with K = round(P / λ) predicted segments, so that every model outputs about the
same number P of poses (P = the category's L). More overlap would otherwise mean more predicted
poses, which lowers PCD by density alone (§V-F); fixing P makes the comparison fair.
"""

from __future__ import annotations

import logging
import time
from typing import Any

from paintnet.experiments.results import line_plot, markdown_table, write_results
from paintnet.experiments.runner import Experiment
from paintnet.experiments.runs import StudyUnavailable

log = logging.getLogger(__name__)

NAME = "lambda"
TITLE = "Sensitivity to λ and overlap (Fig. 8)"


def run(exp: Experiment) -> dict[str, Any]:
    t0 = time.perf_counter()
    cat = exp.budget.lambda_category
    if not exp.has(cat):
        raise StudyUnavailable(f"the lambda study runs on {cat!r}, which the data set lacks")
    poses = exp.budget.traj_points_for(cat)
    rows = []
    for lam, ov in exp.budget.lambda_grid:
        k = max(1, round(poses / lam))
        spec = exp.spec(cat, lambda_points=lam, overlap=ov, attraction=lam > 1, num_segments=k)
        m = exp.evaluate(spec, cat)
        rows.append(
            {
                "lambda": lam,
                "overlap": ov,
                "segments": k,
                "predicted_poses": k * lam,
                "pcd": m["pcd"],
                "pc_percent": m["pc_percent"],
                "train_wall_s": exp.train_wall_s(spec),
                "run": spec.key(),
            }
        )
    series: dict[str, list[tuple[float, float]]] = {}
    for r in rows:
        series.setdefault(f"overlap {r['overlap']}", []).append((r["lambda"], r["pcd"]))
    plot = line_plot(
        exp.out_dir / NAME / "lambda_pcd.png",
        series,
        "λ (poses per segment)",
        "PCD ×10⁴ (test)",
        f"{cat}: ~{poses} predicted poses",
        logy=True,
    )
    wall = time.perf_counter() - t0
    md = "\n".join(
        [
            f"## {TITLE}\n",
            f"Budget `{exp.budget.name}`; category {cat}; about {poses} predicted poses per part.\n",
            markdown_table(
                rows,
                [
                    "lambda",
                    "overlap",
                    "segments",
                    "predicted_poses",
                    "pcd",
                    "pc_percent",
                    "train_wall_s",
                ],
                ["λ", "overlap", "K", "poses", "PCD ×10⁴", "PC %", "train s"],
            ),
            f"\n![{plot.name}]({plot.name})" if plot is not None else "",
        ]
    )
    write_results(
        exp.out_dir / NAME,
        NAME,
        {"budget": exp.budget.to_dict(), "category": cat, "rows": rows, "wall_s": wall},
        md + "\n",
    )
    return {"rows": rows, "wall_s": wall}
