"""Time the reach check (`paintnet reach`): N poses of a synthetic expert program on a robot.

Run by hand (not part of the tests):

    .venv/bin/python benchmarks/bench_reach.py [--poses 5000] [--category cuboids] [--auto]

Takes a generated part's expert program, thins every stroke evenly to about ``--poses`` poses,
and times :func:`paintnet.robot.check_program` with the part mesh (collisions on) from a fixed
base facing the part's largest side stroke — the per-pose work: IK with continuity, limits,
speed, flips, singularity margin, collisions. ``--auto`` also times the base search
(``--stations`` placements). Prints one Markdown row per run for docs/BENCHMARKS.md.
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np

from paintnet.program import Timing
from paintnet.robot import BasePose, check_program, load_robot
from paintnet.robot.placement import thin_program
from paintnet.synth import generate_sample


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--poses", type=int, default=5000)
    ap.add_argument("--category", default="cuboids")
    ap.add_argument("--index", type=int, default=0)
    ap.add_argument("--robot", default="irb6640")
    ap.add_argument("--auto", action="store_true", help="also time --base auto")
    ap.add_argument("--stations", type=int, default=3)
    args = ap.parse_args()
    mesh, full, name = generate_sample(args.category, 0, args.index)
    program = thin_program(full, args.poses)
    k = full.num_poses / program.num_poses
    timing = Timing.per_pose(0.004 * k)  # the expert's 4 ms poses, thinned k times
    robot = load_robot(args.robot)
    # A base 0.5 reach behind the gun of the largest stroke facing sideways, shoulder level.
    strokes = program.strokes()
    side = [s for s in strokes if np.linalg.norm(s[:, 3:5].mean(axis=0)) > 0.5] or strokes
    s = max(side, key=len)
    nozzle = (s[:, :3] - 120.0 * s[:, 3:6]).mean(axis=0)
    u = s[:, 3:5].mean(axis=0)
    u /= max(np.linalg.norm(u), 1e-9)
    xy = nozzle[:2] - 0.5 * robot.reach_mm() * u
    base = BasePose(xy[0], xy[1], nozzle[2] - 780.0, math.degrees(math.atan2(u[1], u[0])))
    runs = [("fixed base", {"base": base})]
    if args.auto:
        runs.append((f"--base auto, {args.stations} stations", {"base": "auto"}))
    cores = len(os.sched_getaffinity(0))
    load = os.getloadavg()[0]
    print(
        f"# {name}: {program.num_poses} poses ({full.num_poses} thinned), {cores} cores, load {load:.1f}"
    )
    print("| run | poses | wall s | poses/s | reachable % | ok % |")
    print("|---|---|---|---|---|---|")
    for label, kw in runs:
        t0 = time.perf_counter()
        rep = check_program(
            program, mesh=mesh, timing=timing, robot=robot, stations=args.stations, **kw
        )
        dt = time.perf_counter() - t0
        print(
            f"| {label} | {program.num_poses} | {dt:.1f} | {program.num_poses / dt:.0f} | "
            f"{rep.reachable_percent:.1f} | {rep.ok_percent:.1f} |"
        )


if __name__ == "__main__":
    main()
