"""Whole expert programs on the paint cell: reachable without collision, per part (issue 15).

Run by hand (not part of the tests); the measured tables in docs/REACH.md come from it:

    paintnet generate --category all --num-samples 4 --seed 7 --out /tmp/reach-data
    taskset -c 0 nice -n 5 .venv/bin/python benchmarks/reach_cell_parts.py \\
        --data /tmp/reach-data --parts cuboids:0,cuboids:1,windows:0 --poses 300 --out rows.jsonl

Each part (``category:index``, the index-th sample folder of that category) has its expert
program thinned evenly to about ``--poses`` poses (``--poses 0``: full density) and timed per
pose at the generator's 4 ms × the thinning, then :func:`paintnet.robot.check_program` runs
with the part mesh, ``base="auto"``, ``--stations`` hanger angles and ``positioner="hanger"``.
One JSON line per part (appended to ``--out`` and printed): reachable without collision %,
the failing statuses by face (top: spraying down, bottom: up, side), the cell's states, pieces,
cycle time and the CPU seconds of the check (process time: the check is single-threaded).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections import Counter
from pathlib import Path

import numpy as np
import trimesh

from paintnet.io.trajectory import read_trajectory
from paintnet.program import Timing
from paintnet.robot import check_program, load_robot
from paintnet.robot.check import GOOD_FINAL
from paintnet.robot.placement import thin_program

FAILURES = ("unreachable", "joint_limit", "collision")


def measure(folder: Path, robot, poses: int, stations: int) -> dict:
    mesh = trimesh.load(next(folder.glob("*.obj")), force="mesh")
    full = read_trajectory(folder / "trajectory.txt")
    program = thin_program(full, poses) if poses > 0 else full
    thinning = full.num_poses / program.num_poses
    c0 = time.process_time()
    rep = check_program(
        program, mesh=mesh, robot=robot, timing=Timing.per_pose(0.004 * thinning),
        stations=stations, positioner="hanger",
    )  # fmt: skip
    cpu = time.process_time() - c0
    dz = program.poses[:, 5]
    face = np.where(dz < -0.7, "top", np.where(dz > 0.7, "bottom", "side"))
    bad = ~np.isin(rep.status, GOOD_FINAL)
    return {
        "part": folder.name,
        "poses": program.num_poses,
        "full_poses": full.num_poses,
        "reachable_without_collision_percent": round(rep.reachable_without_collision_percent, 2),
        "ok_percent": round(rep.ok_percent, 2),
        "failures": {s: rep.count(s) for s in FAILURES if rep.count(s)},
        "failures_by_face": {
            f"{f} {s}": int(n) for (f, s), n in Counter(zip(face[bad], rep.status[bad])).items()
        },
        "wrist_flip_poses": rep.count("wrist_flip"),
        "states": len(rep.stations),
        "added_air_moves": len(rep.pieces()) - program.num_strokes,
        "cycle_time_s": round(rep.cycle_time_s, 1),
        "program_cycle_time_s": round(rep.program_cycle_time_s, 1),
        "cpu_s": round(cpu, 1),
        "load": round(os.getloadavg()[0], 1),
        "notes": list(rep.notes),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, required=True, help="a `paintnet generate` folder")
    ap.add_argument("--parts", required=True, help="category:index,... e.g. cuboids:0")
    ap.add_argument("--poses", type=int, default=300, help="thin to about this many (0: all)")
    ap.add_argument("--stations", type=int, default=4, help="hanger angles")
    ap.add_argument("--robot", default="irb6640")
    ap.add_argument("--out", type=Path, help="append one JSON line per part")
    args = ap.parse_args()
    robot = load_robot(args.robot)
    for spec in args.parts.split(","):
        category, index = spec.split(":")
        folder = sorted(p for p in (args.data / category).iterdir() if p.is_dir())[int(index)]
        row = {"category": category, **measure(folder, robot, args.poses, args.stations)}
        print(json.dumps(row), flush=True)
        if args.out:
            with args.out.open("a", encoding="utf-8") as f:
                f.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main()
