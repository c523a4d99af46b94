"""Few-shot and convergence-speed studies (paper §V-E, Figs. 6 and 7): fine-tuning vs scratch.

A model is pre-trained jointly on cuboids, windows and shelves. On a random subset (fraction f,
seeded by the repetition) of the containers training split, that model is fine-tuned and a fresh
model is trained from scratch with the same schedule; both are scored on the containers test
split. ``few-shot`` varies f at the full schedule; ``convergence`` uses a 90 % shorter schedule
(the paper's 120 of 1200 epochs) at 50 % and 100 % of the data.
"""

from __future__ import annotations

import logging
import time
from typing import Any

import numpy as np

from paintnet.experiments import paper
from paintnet.experiments.results import box_plot, markdown_table, write_results
from paintnet.experiments.runner import Experiment
from paintnet.experiments.runs import StudyUnavailable

log = logging.getLogger(__name__)

TARGET = "containers"
METHODS = ("scratch", "fine-tuned")


def pretrain_spec(exp: Experiment):
    sources = [c for c in paper.CATEGORY_ORDER if c != TARGET and exp.has(c)]
    if not sources:
        raise StudyUnavailable("fine-tuning studies need at least one category besides containers")
    return exp.spec(sources, traj_points=exp.budget.joint_traj_points)


def transfer_study(
    exp: Experiment,
    name: str,
    title: str,
    fractions: tuple[float, ...],
    epochs_list: tuple[int, ...],
) -> dict[str, Any]:
    t0 = time.perf_counter()
    if not exp.has(TARGET):
        raise StudyUnavailable(f"the {name} study needs the {TARGET} category")
    pre = pretrain_spec(exp)
    traj = exp.budget.joint_traj_points
    rows: list[dict[str, Any]] = []
    for epochs in epochs_list:
        for f in fractions:
            for rep in range(exp.budget.repetitions):
                base = exp.spec(
                    TARGET,
                    traj_points=traj,
                    epochs=epochs,
                    train_fraction=f,
                    subset_seed=rep,
                    seed=exp.budget.seed + rep,
                )
                for method in METHODS:
                    spec = base if method == "scratch" else base.with_(init_from=pre)
                    m = exp.evaluate(spec, TARGET)
                    rows.append(
                        {
                            "epochs": epochs,
                            "fraction": f,
                            "repetition": rep,
                            "method": method,
                            "pcd": m["pcd"],
                            "pcd_common": m.get("pcd_common"),
                            "pc_percent": m["pc_percent"],
                            "train_parts": m.get("train_parts"),
                            "train_wall_s": exp.train_wall_s(spec),
                            "run": spec.key(),
                        }
                    )
    summary = summarise(rows)
    plots = []
    for epochs in epochs_list:
        for metric, ylabel in (
            ("pcd_common", "PCD ×10⁴ (containers test, containers scale)"),
            ("pc_percent", "PC % (containers test)"),
        ):
            groups: dict[str, dict[str, list[float]]] = {}
            for r in rows:
                if r["epochs"] == epochs and r[metric] is not None:
                    groups.setdefault(f"{r['fraction']:.1%}".replace(".0%", "%"), {}).setdefault(
                        r["method"], []
                    ).append(r[metric])
            p = box_plot(
                exp.out_dir / name / f"{name}_{metric}_e{epochs}.png",
                groups,
                ylabel,
                f"{title}: {epochs} epochs, {exp.budget.repetitions} repetitions",
            )
            if p is not None:
                plots.append(p.name)
    wall = time.perf_counter() - t0
    md = "\n".join(
        [
            f"## {title}\n",
            f"Budget `{exp.budget.name}`; pre-trained on {'+'.join(pre.categories)} for {pre.epochs} "
            f"epochs (run `{pre.key()}`, {exp.train_wall_s(pre) or float('nan'):.0f} s); "
            f"L = {traj}; {exp.budget.repetitions} repetitions (random training subsets). Median [min, max] over repetitions on the containers test split. "
            "PCD common: in the containers' own normalisation for both models (the fine-tuned model "
            "keeps its pre-training scale, which alone would shrink its own-scale PCD); PCD own: "
            "each model's own normalisation.\n",
            markdown_table(
                summary,
                [
                    "epochs",
                    "fraction",
                    "method",
                    "train_parts",
                    "pcd_common",
                    "pcd",
                    "pc_percent",
                    "n",
                ],
                [
                    "epochs",
                    "train fraction",
                    "model",
                    "train parts",
                    "PCD common ×10⁴",
                    "PCD own ×10⁴",
                    "PC %",
                    "reps",
                ],
            ),
            *[f"\n![{p}]({p})" for p in plots],
        ]
    )
    write_results(
        exp.out_dir / name,
        name,
        {
            "budget": exp.budget.to_dict(),
            "pretrain_run": pre.key(),
            "rows": rows,
            "summary": summary,
            "wall_s": wall,
        },
        md + "\n",
    )
    return {"rows": rows, "summary": summary, "wall_s": wall}


def _stat(values: list[float]) -> str:
    v = np.asarray([x for x in values if x is not None], dtype=float)
    if not len(v):
        return "—"
    return f"{np.median(v):.2f} [{v.min():.2f}, {v.max():.2f}]"


def summarise(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    keys = []
    for r in rows:
        k = (r["epochs"], r["fraction"], r["method"])
        if k not in keys:
            keys.append(k)
    out = []
    for e, f, m in keys:
        sel = [r for r in rows if (r["epochs"], r["fraction"], r["method"]) == (e, f, m)]
        out.append(
            {
                "epochs": e,
                "fraction": f"{f:.1%}".replace(".0%", "%"),
                "method": m,
                "n": len(sel),
                "train_parts": sel[0].get("train_parts"),
                "pcd": _stat([r["pcd"] for r in sel]),
                "pcd_common": _stat([r["pcd_common"] for r in sel]),
                "pc_percent": _stat([r["pc_percent"] for r in sel]),
                "pcd_common_median": float(np.median([r["pcd_common"] for r in sel])),
            }
        )
    return out
