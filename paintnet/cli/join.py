"""``paintnet join``: concatenate predicted segments into strokes (paper §IV-C)."""

from __future__ import annotations

import argparse

HELP = "join a trajectory.txt of single-segment strokes (what predict writes) into strokes"


def add_modifier_arguments(p: argparse.ArgumentParser) -> None:
    """Flags of the optional stroke modifiers (shared with ``paintnet export``)."""
    from paintnet.cli.options import non_negative_float, positive_float

    g = p.add_argument_group("stroke modifiers (applied in this order, all optional)")
    g.add_argument(
        "--min-length-mm", type=non_negative_float, help="drop strokes shorter than this"
    )
    g.add_argument(
        "--resample-mm", type=positive_float, help="resample strokes to this pose spacing"
    )
    g.add_argument(
        "--smooth-sigma", type=non_negative_float, help="Gaussian smoothing, sigma in poses"
    )
    g.add_argument("--order", action="store_true", help="reorder strokes to cut gun-off travel")


def modifiers_from_args(args: argparse.Namespace):
    from paintnet.postprocess.modifiers import build_modifiers

    return build_modifiers(args.min_length_mm, args.resample_mm, args.smooth_sigma, args.order)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from paintnet.cli.options import (
        add_units_argument,
        non_negative_float,
        non_negative_int,
        positive_float,
    )
    from paintnet.cli.timing_flags import add_timing_arguments
    from paintnet.conventions import WEIGHT_ORIENT
    from paintnet.postprocess.concatenate import DEFAULT_TAU

    p.add_argument("--segments", required=True, help="trajectory.txt, every segment its own stroke")
    p.add_argument(
        "--mesh", help="the part's mesh: its vertex mean (and scale) set the normalisation"
    )
    p.add_argument(
        "--scale-mm",
        type=positive_float,
        help="normalisation scale in mm (the model's per-dataset factor); default with --mesh: "
        "the part's max vertex distance",
    )
    p.add_argument(
        "--tau",
        type=non_negative_float,
        default=DEFAULT_TAU,
        help=f"join threshold (default {DEFAULT_TAU})",
    )
    p.add_argument(
        "--overlap", type=non_negative_int, default=1, help="poses shared by consecutive segments"
    )
    p.add_argument(
        "--weight-orient", type=non_negative_float, default=WEIGHT_ORIENT, help="direction weight"
    )
    p.add_argument("--out", required=True, help="output folder for trajectory.txt and join.json")
    add_units_argument(p)
    add_modifier_arguments(p)
    add_timing_arguments(p, "prediction.json")


def run(args: argparse.Namespace) -> int:
    from paintnet.cli.options import mesh_options
    from paintnet.cli.timing_flags import timing_from_args
    from paintnet.errors import InputError
    from paintnet.postprocess.join_files import join_trajectory_file

    if args.mesh is None and args.scale_mm is None:
        raise InputError("paintnet join needs --mesh PART or --scale-mm S to measure tau in")
    joined, out = join_trajectory_file(
        args.segments,
        args.out,
        mesh_path=args.mesh,
        scale_mm=args.scale_mm,
        tau=args.tau,
        overlap=args.overlap,
        weight_orient=args.weight_orient,
        modifiers=modifiers_from_args(args),
        mesh_options=mesh_options(args),
        timing=timing_from_args(args, args.segments, "prediction.json"),
        protected=[args.timing_from] if args.timing_from else (),
    )
    print(f"{joined.num_strokes} strokes, {joined.num_poses} poses -> {out}")
    return 0
