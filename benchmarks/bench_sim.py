"""Benchmark of the paint simulator: full PC evaluation cost vs poses and vertices, fast vs naive.

Part: a 1000 × 600 × 400 mm box; program: a raster over its top and four sides (passes 100 mm
apart, 100 mm run-out past the edges), poses every ``--pose-spacing-mm``; the "prediction" is
the same raster with 5 mm noise and one pass left out. One full PC evaluation = simulate the
reference and the prediction on the same prepared surface and compute the metrics. The naive
baseline is the all-pairs version (every gun position against every vertex, same Embree
occlusion) of :mod:`paintnet.sim.naive`.

Run by hand: ``.venv/bin/python benchmarks/bench_sim.py [--quick]``; prints a Markdown table.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import trimesh

from paintnet.program import Program
from paintnet.sim import SprayParams, evaluate_coverage, gun_samples, prepare_surface
from paintnet.sim.naive import naive_film_um

SIZE_MM = np.array([1000.0, 600.0, 400.0])


def raster(spacing_mm: float, pose_spacing_mm: float, repeat: int = 1) -> Program:
    """Passes over the top (+z) and the four sides of the box, gun normal to each face."""
    strokes = []
    hx, hy, hz = SIZE_MM / 2
    faces = [  # (origin of the face, u axis, v axis, spray direction, u half, v half)
        ((0, 0, hz), (1, 0, 0), (0, 1, 0), (0, 0, -1), hx, hy),
        ((0, -hy, 0), (1, 0, 0), (0, 0, 1), (0, 1, 0), hx, hz),
        ((0, hy, 0), (1, 0, 0), (0, 0, 1), (0, -1, 0), hx, hz),
        ((-hx, 0, 0), (0, 1, 0), (0, 0, 1), (1, 0, 0), hy, hz),
        ((hx, 0, 0), (0, 1, 0), (0, 0, 1), (-1, 0, 0), hy, hz),
    ]
    for _ in range(repeat):
        for o, u, v, d, hu, hv in faces:
            o, u, v, d = (np.asarray(a, float) for a in (o, u, v, d))
            for k, t in enumerate(np.arange(-hv, hv + 1e-9, spacing_mm)):
                n = int(np.ceil((2 * hu + 200) / pose_spacing_mm)) + 1
                s = np.linspace(-hu - 100, hu + 100, n) * (1 if k % 2 == 0 else -1)
                pts = o + s[:, None] * u + t * v
                strokes.append(np.column_stack([pts, np.tile(d, (n, 1))]))
    return Program.from_strokes(strokes)


def perturbed(program: Program, rng: np.random.Generator) -> Program:
    strokes = program.strokes()
    keep = [
        s + np.concatenate([rng.normal(0, 5, 3), [0, 0, 0]])
        for i, s in enumerate(strokes)
        if i != 3
    ]
    return Program.from_strokes(keep)


def timed(fn, repeats: int = 3):
    """Best wall time, the CPU time (all threads) of that run, and the result."""
    best, cpu = np.inf, np.inf
    for _ in range(repeats):
        t, c = time.perf_counter(), time.process_time()
        out = fn()
        wall = time.perf_counter() - t
        if wall < best:
            best, cpu = wall, time.process_time() - c
    return best, cpu, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="fewer sizes, for a smoke run")
    ap.add_argument("--pose-spacing-mm", type=float, default=10.0)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    box = trimesh.creation.box(extents=SIZE_MM)
    edges = [40.0, 20.0] if args.quick else [40.0, 20.0, 10.0, 5.0]
    repeats = [1, 2] if args.quick else [1, 2, 4]

    # warm-up: numba kernel (cached after the first run in a checkout) and embree
    p0 = SprayParams(max_edge_mm=40.0)
    t = time.perf_counter()
    evaluate_coverage(prepare_surface(box, p0), raster(100, 10), None, p0)
    print(f"first call incl. numba load/compile: {time.perf_counter() - t:.2f} s\n")

    print(
        "| max edge mm | eval vertices | poses (ref) | gun positions (ref) | prepare s | full PC eval wall / CPU s | naive all-pairs wall / CPU s | PC % |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for me in edges:
        params = SprayParams(max_edge_mm=me)
        t_prep, _, surf = timed(lambda params=params: prepare_surface(box, params), 1)
        for rep in repeats:
            ref = raster(100, args.pose_spacing_mm, rep)
            pred = perturbed(ref, rng)
            t_eval, c_eval, m = timed(
                lambda s=surf, a=pred, b=ref, q=params: evaluate_coverage(s, a, b, q), 2
            )
            n_pos = len(gun_samples(ref, params))
            naive = "—"
            pairs = n_pos * surf.num_vertices
            if rep == 1 and pairs <= 1.2e8:
                samples = gun_samples(ref, params), gun_samples(pred, params)
                t_n, c_n, _ = timed(
                    lambda s=surf, q=params, g=samples: [
                        naive_film_um(s, x, q, "embree") for x in g
                    ],
                    1,
                )
                naive = f"{t_n:.2f} / {c_n:.2f}"
            print(
                f"| {me:g} | {surf.num_vertices} | {ref.num_poses} | {n_pos} | {t_prep:.2f} | {t_eval:.3f} / {c_eval:.3f} | {naive} | {m['pc_percent']:.2f} |"
            )


if __name__ == "__main__":
    main()
