"""Time the reach check (`paintnet reach`): N poses of a synthetic expert program on a robot.

Run by hand (not part of the tests). The #15 target (5 000 poses in <= 10 s on 2 cores) by wall
clock, on the idle machine:

    taskset -c 0,1 .venv/bin/python benchmarks/bench_reach.py --poses 5000

(first row: wall s and CPU s of 5 000 poses; ``--auto --stations 4 --positioner hanger`` adds
the whole part with the search on a hanger cell).

Takes a generated part's expert program, thins every stroke evenly to about ``--poses`` poses,
and times :func:`paintnet.robot.check_program` with the part mesh (collisions on) from a fixed
base facing the part's largest side stroke — the per-pose work: IK with continuity, limits,
speed, flips, singularity margin, collisions — on the first ``--poses`` poses (4 ms apart, as
generated) of the strokes facing that base, and on the whole part thinned to ``--poses``. ``--auto`` also times the base search
(``--stations`` placements). Prints Markdown rows for docs/BENCHMARKS.md; CPU s is the
process time (the check is single-threaded, so on a loaded machine it is what an idle core's
wall time would be).
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np

from paintnet.program import Program, Timing
from paintnet.robot import BasePose, check_program, load_robot
from paintnet.robot.placement import thin_program
from paintnet.synth import generate_sample


def _first_poses(program: Program, n: int) -> Program:
    """The program's first ``n`` poses in execution order (strokes cut where ``n`` falls)."""
    keep = program.stroke_index < np.inf
    keep[n:] = False
    strokes = [
        program.poses[keep & (program.stroke_index == k)] for k in range(program.num_strokes)
    ]
    return Program.from_strokes(strokes)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--poses", type=int, default=5000)
    ap.add_argument("--category", default="cuboids")
    ap.add_argument("--index", type=int, default=0)
    ap.add_argument("--robot", default="irb6640")
    ap.add_argument("--auto", action="store_true", help="also time --base auto")
    ap.add_argument("--stations", type=int, default=3)
    ap.add_argument("--positioner", default="none", choices=("none", "hanger"))
    args = ap.parse_args()
    mesh, full, name = generate_sample(args.category, 0, args.index)
    robot = load_robot(args.robot)
    # The largest stroke spraying sideways, and a base 0.5 reach behind its gun, shoulder level.
    strokes = full.strokes()
    side = [s for s in strokes if np.linalg.norm(s[:, 3:5].mean(axis=0)) > 0.5] or strokes
    s = max(side, key=len)
    nozzle = (s[:, :3] - 120.0 * s[:, 3:6]).mean(axis=0)
    u = s[:, 3:5].mean(axis=0)
    u /= max(np.linalg.norm(u), 1e-9)
    xy = nozzle[:2] - 0.5 * robot.reach_mm() * u
    base = BasePose(xy[0], xy[1], nozzle[2] - 780.0, math.degrees(math.atan2(u[1], u[0])))
    facing = Program.from_strokes([t for t in strokes if t[:, 3:5].mean(axis=0) @ u > 0.8])
    cases = [
        ("strokes facing the base", _first_poses(facing, args.poses), full, {"base": base}),
        ("whole part, same base", thin_program(full, args.poses), full, {"base": base}),
    ]
    if args.auto:
        cases.append(
            (f"whole part, --base auto, {args.stations} stations, positioner {args.positioner}",
             thin_program(full, args.poses), full,
             {"base": "auto", "stations": args.stations, "positioner": args.positioner})
        )  # fmt: skip
    cores = len(os.sched_getaffinity(0))
    print(f"# {name}, robot {args.robot}, {cores} cores, load {os.getloadavg()[0]:.1f}")
    print("| run | poses | wall s | CPU s | reachable % | ok % |")
    print("|---|---|---|---|---|---|")
    for label, program, src, kw in cases:
        k = src.num_poses / program.num_poses if label.startswith("whole") else 1.0
        timing = Timing.per_pose(0.004 * k)  # the expert's 4 ms poses, thinned k times
        t0, c0 = time.perf_counter(), time.process_time()
        rep = check_program(program, mesh=mesh, timing=timing, robot=robot, **kw)
        dt, dc = time.perf_counter() - t0, time.process_time() - c0
        print(
            f"| {label} | {program.num_poses} | {dt:.1f} | {dc:.1f} | "
            f"{rep.reachable_percent:.1f} | {rep.ok_percent:.1f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
