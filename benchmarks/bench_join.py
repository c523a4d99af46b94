"""Benchmark intra-stroke concatenation: speed (fast vs slow) and graceful degradation with noise.

Run by hand (not part of the tests)::

    .venv/bin/python benchmarks/bench_join.py            # timing + noise sweep with coverage
    .venv/bin/python benchmarks/bench_join.py --no-coverage --repeats 5

Timing: segments of synthetic expert programs (paintnet.synth) resampled to the paper's pose
counts, so K* = 666 (cuboids, 2000 poses) and 1333 (shelves, 4000 poses); "join+write" is
:func:`join_program` (mm in, mm out) plus writing ``trajectory.txt``, i.e. everything after the
network's forward pass. Noise sweep: Gaussian noise of σ (normalised units, every coordinate of
every pose of every segment independently; directions re-normalised) on shuffled expert
segments, then the number of strokes, the fraction of true in-stroke links recovered, and paint
coverage (open simulator, PC against the expert program) of the segments run one by one in a
random order (before) and of the joined strokes (after).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from paintnet.conventions import PAPER_SCALE_FACTORS_MM
from paintnet.data.preprocess import resample_time_uniform
from paintnet.data.segments import make_segments
from paintnet.geometry.normalize import make_normalization
from paintnet.io.trajectory import write_trajectory
from paintnet.postprocess.concatenate import (
    chains_from_links,
    join_program,
    link_costs,
    link_features,
    link_segments,
    link_segments_slow,
)
from paintnet.program import Program

CASES = {"cuboids": (2000, "cuboids-v1"), "shelves": (4000, "shelves-v1")}
ALL = {
    "cuboids": (2000, "cuboids-v1"),
    "windows": (500, "windows-v1"),
    "shelves": (4000, "shelves-v1"),
    "containers": (1000, "containers-v2"),
}


def expert(category: str, index: int, traj_points: int, scale_key: str):
    from paintnet.synth import generate_sample

    mesh, prog, _ = generate_sample(category, 0, index)
    norm = make_normalization(
        np.asarray(mesh.vertices), "per-dataset", PAPER_SCALE_FACTORS_MM[scale_key]
    )
    poses, idx = resample_time_uniform(prog.poses, prog.stroke_index, traj_points)
    ss = make_segments(norm.poses_to_model(poses), idx, 4, 1)
    ref = Program.from_strokes([poses[idx == k] for k in np.unique(idx)])
    return mesh, norm, ss, ref


def _time(fn, repeats: int) -> float:
    best = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best.append(time.perf_counter() - t)
    return statistics.median(best)


def timing(repeats: int) -> None:
    print("| K* (segments) | case | link (fast) ms | join_program ms | join+write ms | slow ms |")
    print("|---|---|---|---|---|---|")
    for cat, (tp, key) in CASES.items():
        _, norm, ss, _ = expert(cat, 0, tp, key)
        perm = np.random.default_rng(0).permutation(ss.num_segments)
        segs = ss.segments[perm]
        prog = Program.from_strokes(list(norm.poses_from_model(segs)))
        fast = _time(lambda s=segs: link_segments(s), repeats)
        jp = _time(lambda p=prog, n=norm: join_program(p, n), repeats)
        with tempfile.TemporaryDirectory() as d:
            out = Path(d) / "trajectory.txt"
            jw = _time(
                lambda p=prog, o=out, n=norm: write_trajectory(o, join_program(p, n)), repeats
            )
        slow = _time(lambda s=segs: link_segments_slow(s), 1)
        assert np.array_equal(link_segments(segs), link_segments_slow(segs))
        print(
            f"| {ss.num_segments} | synth {cat} ({tp} poses) | {1e3 * fast:.1f} | {1e3 * jp:.1f} "
            f"| {1e3 * jw:.1f} | {1e3 * slow:.0f} |"
        )


def noise_sweep(sigmas: list[float], samples: int, coverage: bool) -> None:
    if coverage:
        from paintnet.sim import SprayParams, paint_coverage, simulate_thickness
        from paintnet.sim.surface import prepare_surface

        params = SprayParams()
    head = "| case | σ (norm.) | σ≈mm | strokes expert | strokes joined | in-stroke links found |"
    if coverage:
        head += " PC segments % | PC joined % |"
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    for cat, (tp, key) in CASES.items():
        for index in range(samples):
            mesh, norm, ss, ref = expert(cat, index, tp, key)
            if coverage:
                surface = prepare_surface(mesh, params)
                ref_film = simulate_thickness(surface, ref, params)
            same = ss.stroke_index[:-1] == ss.stroke_index[1:]
            true_links = {(int(i), int(i) + 1) for i in np.flatnonzero(same)}
            for sigma in sigmas:
                rng = np.random.default_rng(1000 + index)
                noisy = ss.segments + rng.normal(scale=sigma, size=ss.segments.shape)
                perm = rng.permutation(ss.num_segments)
                segs_mm = norm.poses_from_model(noisy[perm])  # re-normalises directions
                seg_prog = Program.from_strokes(list(segs_mm))
                joined = join_program(seg_prog, norm)
                chains = [
                    perm[c] for c in chains_from_links(link_segments(norm.poses_to_model(segs_mm)))
                ]
                found = {(int(c[i]), int(c[i + 1])) for c in chains for i in range(len(c) - 1)}
                recall = len(found & true_links) / max(1, len(true_links))
                row = (
                    f"| synth {cat} #{index} | {sigma:g} | {sigma * norm.scale_mm:.0f} "
                    f"| {ref.num_strokes} | {joined.num_strokes} | {100 * recall:.1f} % |"
                )
                if coverage:
                    areas = surface.vertex_areas
                    pc_seg = paint_coverage(
                        simulate_thickness(surface, seg_prog, params), ref_film, areas
                    )
                    pc_join = paint_coverage(
                        simulate_thickness(surface, joined, params), ref_film, areas
                    )
                    row += f" {pc_seg['pc_percent']:.2f} | {pc_join['pc_percent']:.2f} |"
                print(row, flush=True)


def category_table(samples: int) -> None:
    """Noise-free expert segments of every category: what the paper's rule rebuilds at τ=0.15."""
    print(
        "| category | sample | expert strokes | joined strokes | in-stroke links found "
        "| cross-stroke links | max in-stroke cost | min cross-stroke cost |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for cat, (tp, key) in ALL.items():
        for index in range(samples):
            _, _, ss, ref = expert(cat, index, tp, key)
            perm = np.random.default_rng(index).permutation(ss.num_segments)
            chains = [perm[c] for c in chains_from_links(link_segments(ss.segments[perm]))]
            same = ss.stroke_index[:-1] == ss.stroke_index[1:]
            true_links = {(int(i), int(i) + 1) for i in np.flatnonzero(same)}
            found = {(int(c[i]), int(c[i + 1])) for c in chains for i in range(len(c) - 1)}
            end, start = link_features(ss.segments)
            ks = np.flatnonzero(same)
            in_max = float(link_costs(end[ks], start[ks + 1]).max())
            cross = link_costs(end[:, None], start[None])
            cross[ss.stroke_index[:, None] == ss.stroke_index[None, :]] = np.inf
            print(
                f"| {cat} | {index} | {ref.num_strokes} | {len(chains)} "
                f"| {len(found & true_links)}/{len(true_links)} | {len(found - true_links)} "
                f"| {in_max:.4f} | {float(cross.min()):.4f} |",
                flush=True,
            )


def write_example(out_dir: Path, category: str, sigma: float, index: int = 0) -> None:
    """Files for the README picture when no trained model exists: a part, its expert program and
    its noisy shuffled expert segments (one stroke each, as predict writes them)."""
    tp, key = CASES.get(category, (2000, "cuboids-v1"))
    mesh, norm, ss, ref = expert(category, index, tp, key)
    rng = np.random.default_rng(7)
    noisy = ss.segments + rng.normal(scale=sigma, size=ss.segments.shape)
    segs_mm = norm.poses_from_model(noisy[rng.permutation(ss.num_segments)])
    out_dir.mkdir(parents=True, exist_ok=True)
    mesh.export(out_dir / "part.obj")
    write_trajectory(out_dir / "expert.txt", ref)
    write_trajectory(out_dir / "segments.txt", Program.from_strokes(list(segs_mm)))
    print(f"wrote {out_dir}/part.obj, expert.txt, segments.txt (scale {norm.scale_mm:.1f} mm)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--samples", type=int, default=2, help="parts per category in the noise sweep")
    ap.add_argument("--sigmas", default="0,0.005,0.01,0.02,0.04,0.08")
    ap.add_argument("--no-coverage", action="store_true")
    ap.add_argument("--category-samples", type=int, default=4, help="parts per category, no noise")
    ap.add_argument("--skip-timing", action="store_true")
    ap.add_argument("--example", type=Path, help="only write example files (see write_example)")
    ap.add_argument("--example-sigma", type=float, default=0.01)
    args = ap.parse_args()
    if args.example:
        write_example(args.example, "cuboids", args.example_sigma)
        return
    if not args.skip_timing:
        timing(args.repeats)
        print()
    category_table(args.category_samples)
    print()
    noise_sweep([float(s) for s in args.sigmas.split(",")], args.samples, not args.no_coverage)


if __name__ == "__main__":
    main()
