"""Joint training (paper §V-E, Fig. 5): a containers-only model against one trained on all four.

Both use the joint-training L (2000 in the paper) and are evaluated on the containers test split.
The joint model is also scored on the other categories' test splits, for reference.
"""

from __future__ import annotations

import logging
import time
from typing import Any

from paintnet.experiments import paper
from paintnet.experiments.results import markdown_table, write_results
from paintnet.experiments.runner import Experiment
from paintnet.experiments.runs import StudyUnavailable

log = logging.getLogger(__name__)

NAME = "joint"
TITLE = "Joint training (Fig. 5)"
TARGET = "containers"


def run(exp: Experiment) -> dict[str, Any]:
    t0 = time.perf_counter()
    if not exp.has(TARGET):
        raise StudyUnavailable(f"the joint study needs the {TARGET} category")
    cats = [c for c in paper.CATEGORY_ORDER if exp.has(c)]
    traj = exp.budget.joint_traj_points
    single = exp.spec(TARGET, traj_points=traj)
    joint = exp.spec(cats, traj_points=traj)
    rows = []
    for key, label, spec in (
        ("containers-only", "containers-specific model", single),
        ("joint", f"joint training ({'+'.join(cats)})", joint),
    ):
        m = exp.evaluate(spec, TARGET)
        ref = paper.JOINT_CONTAINERS[key]
        rows.append(
            {
                "model": key,
                "label": label,
                "category": TARGET,
                "pcd": m["pcd"],
                "pcd_common": m.get("pcd_common"),
                "scale_mm": m.get("dataset_scale_mm"),
                "pc_percent": m["pc_percent"],
                "paper_pcd": ref["pcd"],
                "paper_pc_percent": ref["pc_percent"],
                "n_test": len(m.get("parts", [])),
                "train_wall_s": exp.train_wall_s(spec),
                "run": spec.key(),
            }
        )
    others = []
    for cat in cats:
        if cat != TARGET:
            m = exp.evaluate(joint, cat)
            others.append(
                {
                    "category": cat,
                    "pcd": m["pcd"],
                    "pc_percent": m["pc_percent"],
                    "n_test": len(m.get("parts", [])),
                }
            )
    wall = time.perf_counter() - t0
    md = "\n".join(
        [
            f"## {TITLE}\n",
            f"Budget `{exp.budget.name}`; L = {traj}. Containers test "
            'split. "PCD own" is in each model\'s own normalisation, as the paper reports it (the '
            "joint model divides by the mean size over all four categories, which alone lowers its "
            'PCD by (s_containers/s_joint)²); "PCD common" rescales both to the containers\' '
            "own per-dataset scale, the fair comparison.\n",
            markdown_table(
                rows,
                [
                    "label",
                    "pcd",
                    "pcd_common",
                    "pc_percent",
                    "paper_pcd",
                    "paper_pc_percent",
                    "scale_mm",
                    "train_wall_s",
                ],
                [
                    "model",
                    "PCD own ×10⁴",
                    "PCD common ×10⁴",
                    "PC %",
                    "paper PCD",
                    "paper PC %",
                    "scale mm",
                    "train s",
                ],
            ),
            "\nThe joint model on the other categories:\n",
            markdown_table(
                others,
                ["category", "pcd", "pc_percent", "n_test"],
                ["category", "PCD ×10⁴", "PC %", "test parts"],
            ),
        ]
    )
    write_results(
        exp.out_dir / NAME,
        NAME,
        {
            "budget": exp.budget.to_dict(),
            "rows": rows,
            "joint_other_categories": others,
            "wall_s": wall,
        },
        md,
    )
    return {"rows": rows, "wall_s": wall}
