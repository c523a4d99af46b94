"""``paintnet view``: a PNG or a self-contained HTML viewer of a trajectory on its part."""

from __future__ import annotations

import argparse

HELP = (
    "draw a trajectory on its part as PNG or an offline interactive 3-D page (film thickness, "
    "before/after, the film laid along the program with --simulate)"
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from paintnet.cli.options import add_units_argument

    p.add_argument("--mesh", help="part mesh (OBJ, PLY, STL, STEP)")
    add_units_argument(p)
    p.add_argument("--trajectory", required=True, help="trajectory.txt to draw")
    p.add_argument("--thickness", help="per-vertex film thickness .npy (paintnet simulate)")
    p.add_argument("--before", help="trajectory.txt to show beside it (e.g. the raw segments)")
    p.add_argument(
        "--simulate",
        action="store_true",
        help="HTML: simulate the film and lay it along the program as the time slider plays",
    )
    p.add_argument("--timing-from", help="sidecar JSON with the program's timing (with --simulate)")
    p.add_argument(
        "--reach",
        help="reach.json of 'paintnet reach' of this trajectory: the robot arm follows its "
        "joint solution as the time slider plays (HTML only; needs the robot extra)",
    )
    p.add_argument("--title", help="picture title")
    p.add_argument("--out", required=True, help="FILE.png or FILE.html")


def run(args: argparse.Namespace) -> int:
    from paintnet.cli.options import mesh_options
    from paintnet.viz.view import render_view

    robot = None
    if args.reach:
        from paintnet.io.trajectory import read_trajectory
        from paintnet.robot.view import reach_view_arm

        robot = reach_view_arm(args.reach, read_trajectory(args.trajectory), args.out)
    out = render_view(
        args.out,
        args.trajectory,
        args.mesh,
        args.thickness,
        args.before,
        title=args.title,
        mesh_options=mesh_options(args),
        simulate=args.simulate,
        timing_path=args.timing_from,
        robot=robot,
    )
    print(out)
    return 0
