"""Inference speed at the paper's configuration: one part's forward, and predict + join + write.

Builds a paper-size run (PointNet++ SSG 'paper' encoder, 5120 points, K* = 666, λ = 4; random
weights — speed does not depend on them) in a temporary folder and times, per part (median of
``--repeats`` after a warm-up):

* ``forward``: FPS + ball query + network on one normalised cloud (what a new part costs);
* ``pipeline``: load mesh, sample the cloud, forward, join (τ = 0.15), write trajectory.txt +
  segments.npy + prediction.json (+ trajectory_joined.txt) — ``paintnet predict --join
  --pace none``; and the same with area pacing, what ``paintnet predict --join`` does for a mesh.

Random weights give segments that rarely join, so the join is also timed on the part's expert
segments (a realistic workload). Usage::

    .venv/bin/python benchmarks/bench_predict.py [--mesh PART.obj] [--repeats 20] [--threads 2]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests.helpers


CPU_TIMES: list[float] = []


def _median_ms(fn, repeats: int, warmup: int = 2) -> float:
    """Median wall ms; the median process CPU ms goes to ``CPU_TIMES`` (robust to a busy host:
    with one thread it is what an idle machine's wall time would be)."""
    for _ in range(warmup):
        fn()
    times, cpu = [], []
    for _ in range(repeats):
        c = time.process_time()
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    CPU_TIMES.append(1e3 * statistics.median(cpu))
    return 1e3 * statistics.median(times)


def _make_part(folder: Path) -> tuple[Path, np.ndarray]:
    import trimesh

    from tests.helpers.tiny_dataset import box_program

    ext = np.array([1200.0, 800.0, 600.0])
    mesh = trimesh.creation.box(extents=ext)
    path = folder / "part.obj"
    mesh.export(path)
    prog = box_program(ext, passes=8, poses_per_pass=125)  # 2000 poses, 2 strokes
    return path, prog.poses


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mesh", help="part to predict (default: a generated 1.2 m box)")
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--threads", type=int, default=0, help="torch threads (0: default)")
    ap.add_argument("--preset", default="paper-cuboids")
    args = ap.parse_args()
    if args.threads:
        import numba

        torch.set_num_threads(args.threads)
        numba.set_num_threads(min(args.threads, numba.config.NUMBA_NUM_THREADS))

    from paintnet.data.segments import make_segments
    from paintnet.model.build import build_model
    from paintnet.postprocess import join_segments
    from paintnet.postprocess.pace import pace_by_area
    from paintnet.predict import (
        load_run,
        mesh_input,
        pace_surface,
        predict_loaded_mesh,
        predict_mesh,
        write_prediction,
    )
    from paintnet.program import Program
    from paintnet.train.checkpoint import save_checkpoint
    from paintnet.train.config import build_config

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        mesh_path, gt_poses = _make_part(tmp)
        if args.mesh:
            mesh_path = Path(args.mesh)
        cfg = build_config(args.preset, categories="cuboids", dataset_scale_mm=888.8)
        model = build_model(cfg.model, seed=0)
        save_checkpoint(
            tmp / "run" / "best.pt",
            model=model.state_dict(),
            config=cfg.to_dict(),
            epoch=0,
            step=0,
            with_rng=False,
        )
        print(
            f"torch {torch.__version__}, threads {torch.get_num_threads()}, preset {args.preset}: "
            f"K*={cfg.model.num_segments} λ={cfg.data.lambda_points} pc={cfg.data.pc_points}, "
            f"{sum(p.numel() for p in model.parameters()) / 1e6:.1f} M weights"
        )
        from paintnet.io.mesh import load_mesh
        from paintnet.predict import predict_normalized

        pts, _ = mesh_input(cfg, load_mesh(mesh_path), "part")
        for precision in ("fp32", "bf16"):
            run = load_run(tmp / "run", "cpu", precision)
            fwd = _median_ms(lambda run=run: predict_normalized(run, pts), args.repeats)
            out = tmp / f"out-{precision}"

            def pipeline(run=run, out=out) -> None:
                pred = predict_mesh(run, mesh_path)
                write_prediction(out, pred, run, join=True)

            def paced(run=run, out=out) -> None:  # `paintnet predict --join` on a mesh
                mesh = load_mesh(mesh_path)
                pred = predict_loaded_mesh(run, mesh, mesh_path.stem)
                write_prediction(out, pred, run, join=True, pace=pace_surface(mesh))

            fwd_cpu = CPU_TIMES[-1]
            pipe = _median_ms(pipeline, max(5, args.repeats // 2))
            pipe_cpu = CPU_TIMES[-1]
            pipe_paced = _median_ms(paced, max(5, args.repeats // 2))
            print(
                f"{precision}: forward (FPS + ball query + net) {fwd:7.1f} ms wall "
                f"({fwd_cpu:.1f} ms CPU)   predict + join + write {pipe:7.1f} ms wall "
                f"({pipe_cpu:.1f} ms CPU)   with area pacing (the CLI default) "
                f"{pipe_paced:7.1f} ms wall ({CPU_TIMES[-1]:.1f} ms CPU)"
            )

        # Components of the pipeline (fp32 run), to see where the time goes.
        run = load_run(tmp / "run", "cpu", "fp32")
        mesh = load_mesh(mesh_path)
        t_load = _median_ms(lambda: load_mesh(mesh_path), args.repeats)
        t_sample = _median_ms(lambda: mesh_input(cfg, mesh, "part"), args.repeats)
        pred = predict_mesh(run, mesh_path)
        t_write = _median_ms(lambda: write_prediction(tmp / "w", pred, run), args.repeats)
        segs = pred.segments.astype(np.float64)
        t_join_rand = _median_ms(lambda: join_segments(segs, 0.15), args.repeats)
        norm = pred.normalization
        gt = make_segments(norm.poses_to_model(gt_poses), np.repeat([0, 1], 1000), 4, 1).segments
        t_join_gt = _median_ms(lambda: join_segments(gt, 0.15), args.repeats)
        t_surf = _median_ms(lambda: pace_surface(mesh), args.repeats)
        surf = pace_surface(mesh)
        expert = Program.from_strokes([gt_poses[:1000], gt_poses[1000:]])
        t_pace = _median_ms(
            lambda: pace_by_area(
                expert, surf.points_mm, surf.normals, surf.areas_mm2, surf.reach_mm
            ),
            args.repeats,
        )
        c = CPU_TIMES[-7:]
        print(
            f"components (wall / CPU ms): load mesh {t_load:.1f}/{c[0]:.1f}, "
            f"sample cloud {t_sample:.1f}/{c[1]:.1f}, write {t_write:.1f}/{c[2]:.1f}, "
            f"join model output {t_join_rand:.1f}/{c[3]:.1f}, "
            f"join {len(gt)} expert segments {t_join_gt:.1f}/{c[4]:.1f}, "
            f"pacing surface ({len(surf.points_mm)} samples) {t_surf:.1f}/{c[5]:.1f}, "
            f"pace the 2-stroke expert program {t_pace:.1f}/{c[6]:.1f}"
        )


if __name__ == "__main__":
    main()
