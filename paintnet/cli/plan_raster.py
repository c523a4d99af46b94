"""``paintnet plan-raster``: the classical plane-slicer raster baseline for one part."""

from __future__ import annotations

import argparse

from paintnet.conventions import GUN_SPEED_MM_S, SAMPLE_DT_S, STANDOFF_MM

HELP = "plan a classical plane-slicer raster program for a part (baseline for learned plans)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    from paintnet.cli.options import add_units_argument, float_in, fraction_below_one
    from paintnet.cli.options import non_negative_float as non_neg
    from paintnet.cli.options import positive_float as pos

    p.add_argument("--mesh", required=True, help="part mesh (OBJ, PLY, STL, STEP)")
    add_units_argument(p)
    p.add_argument("--out", required=True, help="output folder (trajectory.txt, plan.json)")
    p.add_argument(
        "--spacing-mm",
        type=pos,
        default=None,
        help="distance between passes (default: 2 * footprint radius * (1 - overlap))",
    )
    p.add_argument(
        "--overlap", type=fraction_below_one, default=None, help="footprint overlap in [0, 1) (0.5)"
    )
    p.add_argument("--standoff-mm", type=pos, default=STANDOFF_MM, help="nozzle standoff")
    p.add_argument("--min-length-mm", type=non_neg, default=None, help="drop shorter pieces (50)")
    p.add_argument("--join-gap-mm", type=non_neg, default=None, help="join pieces across gaps (50)")
    p.add_argument(
        "--extend-mm", type=non_neg, default=None, help="run passes on past the part's edges (0)"
    )
    p.add_argument("--speed-mm-s", type=pos, default=GUN_SPEED_MM_S, help="gun speed")
    p.add_argument("--dt-s", type=pos, default=SAMPLE_DT_S, help="pose sampling period")
    p.add_argument(
        "--max-tilt-deg",
        type=float_in(0, 90, low_open=True, high_open=True),
        default=None,
        help="max normal tilt (60)",
    )
    p.add_argument(
        "--sides",
        default=None,
        choices=("pca6", "pca2", "xyz6"),
        help="± each principal axis (pca6, default), ± the smallest only (pca2, noether-like), ± x, y, z",
    )
    p.add_argument(
        "--orientation",
        default=None,
        choices=("approach", "normal"),
        help="spray along the side's axis (default) or along the inward surface normal",
    )
    p.add_argument(
        "--face-sides",
        default=None,
        choices=("auto", "two-sided", "as-wound"),
        help="auto (default): outward normals of closed meshes, else two-sided faces",
    )
    p.add_argument(
        "--no-link", action="store_true", help="one stroke per pass (gun off between passes)"
    )


def run(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    from paintnet.cli.options import mesh_options
    from paintnet.io.atomic import atomic_write_text, ensure_outside
    from paintnet.io.mesh import load_mesh
    from paintnet.io.trajectory import write_trajectory
    from paintnet.planners.raster import RasterConfig, plan_raster_detailed, plan_summary
    from paintnet.program import Timing

    out = Path(args.out)
    ensure_outside(out, [args.mesh], writes=("trajectory.txt", "plan.json"))
    given = {
        "spacing_mm": args.spacing_mm,
        "overlap": args.overlap,
        "standoff_mm": args.standoff_mm,
        "min_length_mm": args.min_length_mm,
        "join_gap_mm": args.join_gap_mm,
        "extend_mm": args.extend_mm,
        "speed_mm_s": args.speed_mm_s,
        "dt_s": args.dt_s,
        "max_tilt_deg": args.max_tilt_deg,
        "sides": args.sides,
        "orientation": args.orientation,
        "face_sides": args.face_sides,
    }
    cfg = RasterConfig(
        **{k: v for k, v in given.items() if v is not None}, link_passes=not args.no_link
    )
    mesh = load_mesh(args.mesh, **mesh_options(args))
    plan = plan_raster_detailed(mesh, cfg)
    summary = {"mesh": str(Path(args.mesh).resolve()), **plan_summary(plan, cfg)}
    # the sidecar contract: raster passes run at the constant speed they were sampled at
    timing = Timing.constant_speed(cfg.speed_mm_s)
    summary.update(timing=timing.to_dict(), cycle_time_s=timing.cycle_time_s(plan.program))
    if plan.program.num_poses == 0:
        from paintnet.errors import InputError

        raise InputError("the raster planner found no paintable surface", args.mesh)
    write_trajectory(out / "trajectory.txt", plan.program)
    atomic_write_text(out / "plan.json", json.dumps(summary, indent=2) + "\n")
    print(
        f"plan-raster: {summary['num_strokes']} strokes, {summary['num_poses']} poses, "
        f"{summary['path_length_mm']:.0f} mm, {summary['duration_s']:.1f} s -> {out}"
    )
    return 0
