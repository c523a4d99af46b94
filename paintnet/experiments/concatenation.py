"""Intra-stroke concatenation (paper §V-D, Fig. 4): strokes and coverage before and after joining.

For cuboids and windows, models with and without the attraction loss and the segment overlap
(and, in the ablation, with only one of the two) predict segments for every test part. Before
joining, each segment is executed as its own stroke (PC "before"); after joining with τ
(:func:`paintnet.postprocess.concatenate.join_segments`, τ = 0.15 in the paper) the strokes are
executed as a program (PC "after"). Stroke counts are compared with the expert's. A τ sweep shows
how the stroke count and PC trade off.
"""

from __future__ import annotations

import json
import logging
import time
from typing import Any

import numpy as np

from paintnet.experiments import paper
from paintnet.experiments.results import line_plot, markdown_table, write_results
from paintnet.experiments.runner import Experiment
from paintnet.io.atomic import atomic_write_text
from paintnet.program import Program

log = logging.getLogger(__name__)

NAME = "concatenation"
TITLE = "Intra-stroke concatenation (Fig. 4)"
CATEGORIES = ("cuboids", "windows")
PAPER_TAU = 0.15
LAMBDA = 4
"""Poses per segment of every model in this study (the paper's λ)."""

VARIANTS: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("without", "✗ attraction, ✗ overlap", {"overlap": 0, "attraction": False}),
    ("with", "✓ attraction, ✓ overlap", {"overlap": 1, "attraction": True}),
    ("attraction-only", "✓ attraction, ✗ overlap", {"overlap": 0, "attraction": True}),
    ("overlap-only", "✗ attraction, ✓ overlap", {"overlap": 1, "attraction": False}),
)


def _strokes_program(strokes: list[np.ndarray], norm: Any) -> Program:
    return Program.from_strokes([norm.poses_from_model(s) for s in strokes])


def score_part(
    exp: Experiment, category: str, pred: Any, overlap: int, taus: tuple[float, ...]
) -> dict[str, Any]:
    """Stroke counts and PC of one test part's prediction, before joining and per τ."""
    from paintnet.postprocess.concatenate import join_segments
    from paintnet.sim import segments_program

    norm = pred.normalization
    segs = pred.segments
    before = exp.coverage(category, pred.name, segments_program(norm.poses_from_model(segs)))
    expert = exp.expert_program(category, pred.name)
    out: dict[str, Any] = {
        "name": pred.name,
        "segments": len(segs),
        "expert_strokes": expert.num_strokes,
        "pc_before": before,
        "taus": {},
    }
    for tau in sorted({*taus, PAPER_TAU}):
        strokes = join_segments(segs, tau, norm.weight_orient, overlap)
        pc = exp.coverage(category, pred.name, _strokes_program(strokes, norm))
        out["taus"][f"{tau:g}"] = {
            "strokes": len(strokes),
            "pc_after": pc,
            "long_strokes": sum(len(s) > 2 * segs.shape[1] for s in strokes),
        }
    return out


def run(exp: Experiment) -> dict[str, Any]:
    t0 = time.perf_counter()
    cats = [c for c in CATEGORIES if exp.has(c)]
    variants = VARIANTS if exp.budget.concat_ablation else VARIANTS[:2]
    rows: list[dict[str, Any]] = []
    sweep: list[dict[str, Any]] = []
    for cat in cats:
        for key, label, kw in variants:
            spec = exp.spec(cat, lambda_points=LAMBDA, **kw)
            taus = "_".join(f"{t:g}" for t in sorted({*exp.budget.taus, PAPER_TAU}))
            cache = exp.run_dir(spec) / f"concat-{exp.folder(cat)}-tau{taus}.json"
            if cache.is_file():
                parts = json.loads(cache.read_text(encoding="utf-8"))
            else:
                preds = exp.predictions(spec, cat)
                parts = [score_part(exp, cat, p, kw["overlap"], exp.budget.taus) for p in preds]
                atomic_write_text(cache, json.dumps(parts, indent=2) + "\n")
            tau_key = f"{PAPER_TAU:g}"
            ref = paper.CONCATENATION_PC.get(cat, {}).get(key)
            rows.append(
                {
                    "category": cat,
                    "variant": key,
                    "label": label,
                    "pc_before": float(np.mean([p["pc_before"] for p in parts])),
                    "pc_after": float(np.mean([p["taus"][tau_key]["pc_after"] for p in parts])),
                    "segments": float(np.mean([p["segments"] for p in parts])),
                    "strokes_after": float(np.mean([p["taus"][tau_key]["strokes"] for p in parts])),
                    "expert_strokes": float(np.mean([p["expert_strokes"] for p in parts])),
                    "paper_pc_before": ref[0] if ref else None,
                    "paper_pc_after": ref[1] if ref else None,
                    "n_test": len(parts),
                    "run": spec.key(),
                }
            )
            for tau in sorted({*exp.budget.taus, PAPER_TAU}):
                k = f"{tau:g}"
                sweep.append(
                    {
                        "category": cat,
                        "variant": key,
                        "tau": tau,
                        "strokes": float(np.mean([p["taus"][k]["strokes"] for p in parts])),
                        "pc_after": float(np.mean([p["taus"][k]["pc_after"] for p in parts])),
                        "expert_strokes": float(np.mean([p["expert_strokes"] for p in parts])),
                    }
                )
    wall = time.perf_counter() - t0
    plots = _plots(exp, sweep, cats)
    md = render(rows, sweep, exp, wall, plots)
    write_results(
        exp.out_dir / NAME,
        NAME,
        {"budget": exp.budget.to_dict(), "rows": rows, "tau_sweep": sweep, "wall_s": wall},
        md,
    )
    return {"rows": rows, "tau_sweep": sweep, "wall_s": wall}


def _plots(exp: Experiment, sweep: list[dict[str, Any]], cats: list[str]) -> list[str]:
    paths = []
    for cat in cats:
        for metric, ylabel in (("strokes", "strokes after joining"), ("pc_after", "PC after (%)")):
            series: dict[str, list[tuple[float, float]]] = {}
            for r in sweep:
                if r["category"] == cat:
                    series.setdefault(r["variant"], []).append((r["tau"], r[metric]))
            if metric == "strokes":
                exp_strokes = next(r["expert_strokes"] for r in sweep if r["category"] == cat)
                series["expert"] = [(t, exp_strokes) for t, _ in next(iter(series.values()))]
            p = line_plot(
                exp.out_dir / NAME / f"tau_{metric}_{cat}.png",
                series,
                "τ",
                ylabel,
                f"{cat}: τ sensitivity",
                logy=metric == "strokes",
            )
            if p is not None:
                paths.append(p.name)
    return paths


def render(
    rows: list[dict[str, Any]],
    sweep: list[dict[str, Any]],
    exp: Experiment,
    wall_s: float,
    plots: list[str],
) -> str:
    out = [
        f"## {TITLE}\n",
        f"Budget `{exp.budget.name}`; λ = {LAMBDA}; τ = {PAPER_TAU} "
        "(normalised units). PC before: every segment executed as its own stroke. Paper values "
        "(single examples, not test means) in the last two columns.\n",
        markdown_table(
            rows,
            [
                "category",
                "label",
                "segments",
                "strokes_after",
                "expert_strokes",
                "pc_before",
                "pc_after",
                "paper_pc_before",
                "paper_pc_after",
            ],
            [
                "category",
                "model",
                "segments",
                "strokes (joined)",
                "strokes (expert)",
                "PC before %",
                "PC after %",
                "paper before",
                "paper after",
            ],
        ),
        "\n### τ sensitivity\n",
        markdown_table(
            sweep,
            ["category", "variant", "tau", "strokes", "expert_strokes", "pc_after"],
            ["category", "model", "τ", "strokes", "expert strokes", "PC after %"],
        ),
    ]
    out += [f"\n![{p}]({p})" for p in plots]
    return "\n".join(out) + "\n"
