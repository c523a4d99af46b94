"""Tables III and IV: PCD and PC per category for the baselines and for λ = 10 and λ = 4.

Methods (paper §V-B): point-wise prediction (λ = 1, no attraction), multi-path regression
(cuboids only: a fixed number of whole strokes), ours with λ = 10 and λ = 4 (overlap 1, attraction
0.5). Every model is trained per category with the same hyper-parameters and evaluated on the
test split: PCD ×10⁴ of all predicted poses against the expert poses, PC of the disconnected
segments executed in the simulator. The raster planner (noether-style plane slicer) adds a
classical reference PC.
"""

from __future__ import annotations

import json
import logging
import time
from typing import Any

import numpy as np

from paintnet.experiments import paper
from paintnet.experiments.results import markdown_table, write_results
from paintnet.experiments.runner import Experiment
from paintnet.io.atomic import atomic_write_text

log = logging.getLogger(__name__)

NAME = "segments"
TITLE = "Segments prediction (Tables III and IV)"

METHODS: tuple[tuple[str, str, dict[str, Any]], ...] = (
    (
        "pointwise",
        "Point-wise prediction (λ=1)",
        {"lambda_points": 1, "overlap": 0, "attraction": False},
    ),
    (
        "multipath",
        "Multi-path regression",
        {"kind": "multipath", "lambda_points": 1, "overlap": 0, "attraction": False},
    ),
    ("lambda10", "Ours (λ=10)", {"lambda_points": 10, "overlap": 1, "attraction": True}),
    ("lambda4", "Ours (λ=4)", {"lambda_points": 4, "overlap": 1, "attraction": True}),
)
MULTIPATH_CATEGORIES = ("cuboids",)


def method_spec(exp: Experiment, key: str, category: str):
    """The :class:`RunSpec` of one method on one category (shared with other studies)."""
    kw = dict(next(m for m in METHODS if m[0] == key)[2])
    if key == "multipath":
        kw["num_segments"] = exp.budget.multipath_strokes
    return exp.spec(category, **kw)


def raster_coverage(exp: Experiment, category: str) -> dict[str, Any]:
    """PC of the raster baseline on every test part of ``category`` (cached as JSON)."""
    from paintnet.planners import RasterConfig, plan_raster

    path = exp.out_dir / "baselines" / f"raster-{exp.folder(category)}.json"
    if path.is_file():
        return json.loads(path.read_text(encoding="utf-8"))
    parts: list[dict[str, Any]] = []
    for name in exp.test_names(category)[: exp.budget.max_test]:
        t0 = time.perf_counter()
        program = plan_raster(exp.mesh(category, name), RasterConfig())
        pc = exp.coverage(category, name, program)
        parts.append(
            {
                "name": name,
                "pc_percent": pc,
                "strokes": program.num_strokes,
                "poses": len(program.poses),
                "wall_s": time.perf_counter() - t0,
            }
        )
    out = {
        "pc_percent": float(np.mean([p["pc_percent"] for p in parts])) if parts else None,
        "parts": parts,
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(out, indent=2) + "\n")
    return out


def run(exp: Experiment) -> dict[str, Any]:
    t0 = time.perf_counter()
    cats = [c for c in paper.CATEGORY_ORDER if exp.has(c)]
    rows: list[dict[str, Any]] = []
    for key, label, _ in METHODS:
        for cat in cats:
            if key == "multipath" and cat not in MULTIPATH_CATEGORIES:
                continue
            spec = method_spec(exp, key, cat)
            m = exp.evaluate(spec, cat)
            rows.append(
                {
                    "method": key,
                    "label": label,
                    "category": cat,
                    "pcd": m["pcd"],
                    "pc_percent": m["pc_percent"],
                    "n_test": len(m.get("parts", [])),
                    "train_wall_s": exp.train_wall_s(spec),
                    "run": spec.key(),
                    "paper_pcd": paper.TABLE3_PCD.get(key, {}).get(cat),
                    "paper_pc_percent": paper.TABLE4_PC.get(key, {}).get(cat),
                }
            )
    for cat in cats:
        r = raster_coverage(exp, cat)
        rows.append(
            {
                "method": "raster",
                "label": "Raster baseline (plane slicer)",
                "category": cat,
                "pcd": None,
                "pc_percent": r["pc_percent"],
                "n_test": len(r["parts"]),
            }
        )
    wall = time.perf_counter() - t0
    md = render(rows, cats, exp, wall)
    for cat in cats[: exp.budget.pose_plots]:
        plot = qualitative_plot(exp, cat)
        if plot is not None:
            md += f"\n![{plot.name}]({plot.name})\n"
    write_results(
        exp.out_dir / NAME, NAME, {"budget": exp.budget.to_dict(), "rows": rows, "wall_s": wall}, md
    )
    return {"rows": rows, "wall_s": wall}


def qualitative_plot(exp: Experiment, category: str):
    """Predicted pose positions (mm) of every method on the first test part, and the expert's."""
    from paintnet.experiments.results import poses_plot
    from paintnet.experiments.runner import load_predictions

    name = exp.test_names(category)[0]
    panels = []
    for key, label, _ in METHODS:
        if key == "multipath" and category not in MULTIPATH_CATEGORIES:
            continue
        path = exp.run_dir(method_spec(exp, key, category)) / f"eval-{exp.folder(category)}"
        path = path / "segments.npz"
        if not path.is_file():
            continue
        pred = next((p for p in load_predictions(path) if p.name == name), None)
        if pred is not None:
            mm = pred.normalization.poses_from_model(pred.segments.reshape(-1, 6).astype(float))
            panels.append((label.replace(" prediction", ""), mm))
    panels.append(("expert", exp.expert_program(category, name).poses[::20]))
    return poses_plot(
        exp.out_dir / NAME / f"poses_{category}.png",
        panels,
        f"{category} test part {name}: pose positions (mm)",
    )


def _cell(v: Any, ref: Any, fmt: str) -> str:
    if v is None:
        return "—"
    s = format(v, fmt) if abs(v) < 1e5 else f"{v:.3g}"
    if ref is not None:
        r = format(ref, fmt) if abs(ref) < 1e5 else f"{ref:.3g}"
        s += f" ({r})"
    return s


def render(rows: list[dict[str, Any]], cats: list[str], exp: Experiment, wall_s: float) -> str:
    """Two paper-style tables, ours with the paper's value in parentheses."""
    labels = []
    for r in rows:
        if r["label"] not in labels:
            labels.append(r["label"])
    by = {(r["label"], r["category"]): r for r in rows}
    out = [
        f"## {TITLE}\n",
        f"Budget `{exp.budget.name}`. "
        "Cells: ours (paper). PCD ×10⁴ in normalised units, lower is better; PC (%) of the "
        "disconnected segments in the open simulator, higher is better.\n",
    ]
    for metric, ref_key, fmt, title in (
        ("pcd", "paper_pcd", ".2f", "Table III — PCD ×10⁴"),
        ("pc_percent", "paper_pc_percent", ".1f", "Table IV — paint coverage (%)"),
    ):
        table = []
        for lab in labels:
            if metric == "pcd" and lab.startswith("Raster"):
                continue
            row = {"method": lab}
            for c in cats:
                hit = by.get((lab, c))
                row[c] = _cell(hit[metric], hit.get(ref_key), fmt) if hit else "—"
            table.append(row)
        out.append(f"### {title}\n")
        out.append(markdown_table(table, ["method", *cats], ["", *cats]))
    return "\n".join(out)
