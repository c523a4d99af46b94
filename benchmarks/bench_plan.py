"""Speed of ``paintnet plan`` on one part of ≤ 20 k vertices (target: ≤ 30 s on 2 cores).

    python benchmarks/bench_plan.py [--checkpoint RUN] [--mesh PART.obj] [--report] [--cell auto]

Without ``--mesh`` it plans a generated 20 k-vertex part: a 1200 x 800 mm tray (open, wavy
floor, 150 mm walls). Without ``--checkpoint`` completion plans everything (the slowest case:
nothing comes from the sketch). ``--cell`` adds the robot-cell check in the loop (issue 23's
target: ≤ 60 s with it; the ``robot`` extra). Prints wall and CPU seconds per stage (CPU counts every thread,
so CPU > wall means the cores were used in parallel; wall ≫ CPU/cores means the machine was
shared).
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np


def tray(nx: int = 140, ny: int = 100) -> object:
    """An open tray: wavy floor (flat at the rim) plus four 150 mm walls, ~17 k vertices."""
    import trimesh

    x = np.linspace(-600, 600, nx)
    y = np.linspace(-400, 400, ny)
    X, Y = np.meshgrid(x, y, indexing="ij")
    taper = np.sin(np.pi * (X + 600) / 1200) * np.sin(np.pi * (Y + 400) / 800)  # 0 at the rim
    Z = 20 * np.sin(X / 150.0) * np.cos(Y / 200.0) * taper
    v = np.stack([X, Y, Z], -1).reshape(-1, 3)
    idx = np.arange(nx * ny).reshape(nx, ny)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    f = np.concatenate(
        [np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)]
    )
    floor = trimesh.Trimesh(v, f, process=False)
    walls = []
    for (x0, y0), (x1, y1) in [((-600, -400), (600, -400)), ((600, -400), (600, 400)),
                               ((600, 400), (-600, 400)), ((-600, 400), (-600, -400))]:  # fmt: skip
        n = 60
        t = np.linspace(0, 1, n)
        zs = np.linspace(0, 150, 12)
        P = np.array([[x0 + s * (x1 - x0), y0 + s * (y1 - y0), z] for s in t for z in zs])
        ii = np.arange(n * len(zs)).reshape(n, len(zs))
        a, b, c, d = ii[:-1, :-1], ii[1:, :-1], ii[1:, 1:], ii[:-1, 1:]
        ff = np.concatenate(
            [np.stack([a, c, b], -1).reshape(-1, 3), np.stack([a, d, c], -1).reshape(-1, 3)]
        )
        walls.append(trimesh.Trimesh(P, ff, process=False))
    return trimesh.util.concatenate([floor, *walls])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--checkpoint")
    ap.add_argument("--mesh")
    ap.add_argument("--report", action="store_true", help="also draw report.html")
    ap.add_argument("--out", default="/tmp/bench_plan")
    ap.add_argument("--cell", default="none", choices=("none", "auto", "robot", "hanger"))
    args = ap.parse_args()

    from paintnet.io.mesh import load_mesh
    from paintnet.plan import PlanConfig, plan_part, write_plan
    from paintnet.plan.cell import CellConfig
    from paintnet.sim import SprayParams

    mesh = load_mesh(args.mesh) if args.mesh else tray()
    run = None
    if args.checkpoint:
        from paintnet.predict import load_run

        run = load_run(args.checkpoint)
    cfg = PlanConfig(use_sketch=run is not None, cell=CellConfig(cell=args.cell))
    # warm-up: numba kernels are compiled (and cached) on first use
    import trimesh

    plan_part(trimesh.creation.box((300, 200, 100)), cfg=PlanConfig(baseline=False),
              progress=lambda m: None)  # fmt: skip
    w0, c0 = time.perf_counter(), time.process_time()
    res = plan_part(mesh, run, "bench", cfg, SprayParams(), progress=print)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    extra = {}
    if args.report:
        w1 = time.perf_counter()
        write_plan(args.out, res, cfg, SprayParams(), {}, report=True, mesh=mesh)
        extra["report_wall_s"] = time.perf_counter() - w1
    print(
        json.dumps(
            {
                "mesh_vertices": len(mesh.vertices),
                "eval_vertices": res.surface.num_vertices,
                "cores": os.cpu_count(),
                "load_avg_1min": os.getloadavg()[0],
                "wall_s": wall,
                "cpu_s": cpu,
                "stage_wall_s": res.seconds,
                "final_paintable_above_target_percent": res.metrics["final"][
                    "paintable_above_target_percent"
                ],
                "strokes": res.program.num_strokes,
                "reach": None
                if res.reach is None
                else {
                    "cell": res.info["reach"]["cell"],
                    "reachable_without_collision_percent": res.info["reach"][
                        "reachable_without_collision_percent"
                    ],
                    "robot_cycle_time_s": res.info["robot_cycle_time_s"],
                    "program_cycle_time_s": res.metrics["final"]["cycle_time_s"],
                },
                **extra,
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
