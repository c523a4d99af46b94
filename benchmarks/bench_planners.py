"""Benchmark of the plane-slicer raster baseline: planning time and coverage in the open simulator.

Parts: a 600 × 400 × 300 mm box, the concave test parts of ``tests/planners/parts.py`` (a block
with a 200 mm deep pocket, an open-front shelf with two compartments) and, when
``paintnet.synth`` is importable, ``--seeds`` synthetic parts of each category with their expert
programs (for PaintNet's PC against the expert). Variants: the default (± the three principal
axes), ``extend`` (50 mm run-out past pass ends) and ``pca2`` (noether-like: ± the smallest
principal axis only).

Run by hand from the repository root: ``PYTHONPATH=. .venv/bin/python benchmarks/bench_planners.py
[--seeds 2] [--no-synth]``; prints a Markdown table.
"""

from __future__ import annotations

import argparse
import importlib
import time

import numpy as np
import trimesh

from paintnet.planners import RasterConfig, plan_raster
from paintnet.program import Program
from paintnet.sim import simulate_part

VARIANTS = {
    "default": RasterConfig(),
    "extend50": RasterConfig(extend_mm=50.0),
    "pca2": RasterConfig(sides="pca2"),
}


def generated_parts() -> list[tuple[str, trimesh.Trimesh, Program | None]]:
    from tests.planners.parts import open_shelf, pocket_box

    box = trimesh.creation.box((600.0, 400.0, 300.0))
    return [
        ("box", box, None),
        ("pocket block", pocket_box(), None),
        ("open shelf", open_shelf(), None),
    ]


def synth_parts(seeds: int) -> list[tuple[str, trimesh.Trimesh, Program | None]]:
    from paintnet.synth.paths import execute

    out = []
    for cat in ("cuboids", "windows", "shelves", "containers"):
        mod = importlib.import_module(f"paintnet.synth.{cat}")
        for seed in range(seeds):
            part = mod.build(np.random.default_rng(seed)).centred()
            expert = Program.from_strokes(
                [execute(*w.arrays(), 400.0, 0.004) for w in part.strokes]
            )
            out.append((f"{cat} #{seed}", part.mesh, expert))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2, help="synthetic parts per category")
    ap.add_argument("--no-synth", action="store_true")
    args = ap.parse_args()
    parts = generated_parts() + ([] if args.no_synth else synth_parts(args.seeds))
    print(
        "| part | faces | variant | plan s | strokes | spray s | painted % | ≥ target % | PC % | expert ≥ target % |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, mesh, expert in parts:
        for vname, cfg in VARIANTS.items():
            t0 = time.perf_counter()
            prog = plan_raster(mesh, cfg)
            t_plan = time.perf_counter() - t0
            m = simulate_part(mesh, prog, expert).metrics
            pc = "–" if expert is None else f"{m['pc_percent']:.1f}"
            ref = "–" if expert is None else f"{m['reference']['area_above_target_percent']:.1f}"
            print(
                f"| {name} | {len(mesh.faces)} | {vname} | {t_plan:.2f} | {prog.num_strokes} | "
                f"{prog.num_poses * cfg.dt_s:.0f} | {m['painted_area_percent']:.1f} | "
                f"{m['area_above_target_percent']:.1f} | {pc} | {ref} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
