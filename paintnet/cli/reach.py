"""``paintnet reach``: will a robot run this program? Reach, limits, collisions, cycle time."""

from __future__ import annotations

import argparse

HELP = "check a trajectory.txt on a robot: reachability, joint limits, collisions, cycle time"


def add_arguments(p: argparse.ArgumentParser) -> None:
    from paintnet.cli.options import add_units_argument, non_negative_float, positive_int
    from paintnet.cli.options import positive_float as pos
    from paintnet.conventions import STANDOFF_MM

    p.add_argument("--trajectory", required=True, help="trajectory.txt (mm, degrees, strokeId)")
    p.add_argument("--mesh", help="the part: collisions and placement need it")
    add_units_argument(p)
    p.add_argument(
        "--robot",
        default="irb6640",
        help="built-in robot (irb6640, kr16), a DH table .json or a .urdf (default irb6640)",
    )
    p.add_argument(
        "--base",
        default="auto",
        help="'auto' (search the placement) or x,y,z,yaw_deg (mm, deg; write --base=-1500,0,0,0 "
        "when x is negative)",
    )
    p.add_argument("--track-mm", type=pos, help="linear track under the robot, its length")
    p.add_argument(
        "--stations",
        type=positive_int,
        default=1,
        help="with --base auto: up to N robot placements (sides of the part), or with "
        "--positioner hanger N hanger angles; each face-run from the one that runs it best "
        "(default 1)",
    )
    p.add_argument(
        "--positioner",
        choices=("none", "hanger"),
        default="none",
        help="with --base auto: 'hanger' = one robot, the part on a rotary hanger with a hoist; "
        "--stations angles, each face-run of a stroke from the angle that reaches it best "
        "(default none: every station another robot)",
    )
    p.add_argument(
        "--no-split",
        action="store_true",
        help="never cut a stroke between stations (default: with several stations, strokes "
        "are cut where they turn a corner, with an air move between)",
    )
    p.add_argument(
        "--timing-from",
        help="JSON with a top-level 'timing' (prediction.json, plan.json); default constant speed",
    )
    p.add_argument("--standoff-mm", type=pos, default=STANDOFF_MM, help="nozzle to deposit point")
    p.add_argument("--gun-length-mm", type=pos, default=300.0, help="flange to nozzle")
    p.add_argument("--gun-radius-mm", type=non_negative_float, default=40.0, help="gun body radius")
    p.add_argument(
        "--gun-angle-deg",
        type=non_negative_float,
        default=0.0,
        help="angle of the gun head: spray axis to gun body (0 = straight gun, default; 45 or "
        "90 for angled heads, whose roll is then chosen for clearance)",
    )
    p.add_argument(
        "--joint-targets", help="also write joint-space programs: rapid, krl or rapid,krl"
    )
    p.add_argument("--no-picture", action="store_true", help="skip reach.png")
    p.add_argument("--out", required=True, help="output folder (reach.json, reach.png)")


def run(args: argparse.Namespace) -> int:
    import json
    import logging
    from pathlib import Path

    from paintnet.errors import InputError
    from paintnet.io.atomic import atomic_write_text, ensure_outside
    from paintnet.io.trajectory import read_trajectory
    from paintnet.program import Timing
    from paintnet.robot import ReachConfig, check_program

    inputs = [p for p in (args.trajectory, args.mesh, args.timing_from) if p]
    writes = ["reach.json", "reach.png", "joints_s0.mod", "joints_s0.src"]
    ensure_outside(args.out, inputs, writes=writes)
    program = read_trajectory(args.trajectory)
    mesh = None
    if args.mesh:
        from paintnet.cli.options import mesh_options
        from paintnet.io.mesh import load_mesh

        mesh = load_mesh(args.mesh, **mesh_options(args))
    timing = None
    if args.timing_from:
        try:
            doc = json.loads(Path(args.timing_from).read_text(encoding="utf-8"))
            timing = Timing.from_dict(doc["timing"])
        except (OSError, ValueError, KeyError, TypeError) as e:
            raise InputError(f"no usable top-level 'timing': {e}", args.timing_from) from e
    formats = [f for f in (args.joint_targets or "").split(",") if f]
    bad = [f for f in formats if f not in ("rapid", "krl")]
    if bad:
        raise InputError(f"--joint-targets: unknown format(s) {bad}; use rapid, krl")
    cfg = ReachConfig(
        standoff_mm=args.standoff_mm,
        gun_length_mm=args.gun_length_mm,
        gun_radius_mm=args.gun_radius_mm,
        gun_angle_deg=args.gun_angle_deg,
    )
    report = check_program(
        program,
        mesh=mesh,
        timing=timing,
        robot=args.robot,
        base=args.base,
        track_mm=args.track_mm,
        config=cfg,
        stations=args.stations,
        positioner=args.positioner,
        split_corners=False if args.no_split else None,
    )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "reach.json", json.dumps(report.to_dict(), indent=1) + "\n")
    files = [out / "reach.json"]
    if formats:
        from paintnet.robot.joint_targets import write_joint_targets

        files += write_joint_targets(report, program, out, formats)
    if not args.no_picture:
        from paintnet.viz.reach import render_reach_png

        bases = [b.translation() for b in (report.bases or (report.base,))]
        v, f = (None, None) if mesh is None else (mesh.vertices, mesh.faces)
        try:
            png = render_reach_png(
                out / "reach.png", program, report.status, v, f, bases, report.summary()
            )
            files.append(png)
        except ImportError:
            logging.getLogger(__name__).warning(
                "reach.png skipped: matplotlib is missing (pip install 'paintnet[viz]')"
            )
    print(report.summary())
    for path in files:
        print(path)
    return 0
