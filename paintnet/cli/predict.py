"""``paintnet predict``: predicted segments (mm, the part's frame) for one mesh or point cloud."""

from __future__ import annotations

import argparse

HELP = "predict spray segments for a part (mesh or point cloud) with a trained run"


def add_arguments(p: argparse.ArgumentParser) -> None:
    from paintnet.cli.options import (
        add_model_device_arguments,
        add_units_argument,
        non_negative_float,
    )

    p.add_argument(
        "--checkpoint",
        required=True,
        help="run folder (best.pt), checkpoint file or shipped model name (`paintnet models`)",
    )
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--mesh", help="part mesh: OBJ, PLY, STL, STEP")
    src.add_argument("--points", help="scanned point cloud (PLY, XYZ, NPY); centred on its mean")
    add_units_argument(p)
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument(
        "--join",
        nargs="?",
        const="auto",
        default=None,
        choices=("auto", "tau", "masks"),
        help="also join segments into strokes (trajectory_joined.txt): by the path masks of a "
        "--kind masks run, else by tau-concatenation; --join tau / --join masks to choose",
    )
    p.add_argument(
        "--tau", type=non_negative_float, default=None, help="joining threshold (default 0.15)"
    )
    p.add_argument(
        "--pace",
        choices=("area", "none"),
        default=None,
        help="how the joined poses are spaced along each stroke: 'area' (the default for a "
        "mesh) re-spaces them by the surface each stretch serves, same paths and spray time; "
        "'none' keeps the network's spacing (the only choice for a point cloud)",
    )
    p.add_argument(
        "--format",
        default=None,
        help="also export the (joined) program: comma list of paintnet,csv,json,rapid,krl",
    )
    add_model_device_arguments(p)


PREDICT_FILES = (
    "trajectory.txt",
    "segments.npy",
    "prediction.json",
    "trajectory_joined.txt",
    "mask_logits.npy",
)
"""What ``paintnet predict`` writes into ``--out`` (exports go to ``--out/export``)."""


def run(args: argparse.Namespace) -> int:
    from paintnet.cli.options import mesh_options
    from paintnet.errors import InputError
    from paintnet.io.atomic import ensure_outside
    from paintnet.predict import (
        load_run,
        pace_surface,
        predict_cloud,
        predict_loaded_mesh,
        write_prediction,
    )

    src = args.mesh or args.points
    if args.pace is not None and args.join is None:
        raise InputError("--pace spaces the joined program's poses: give --join with it")
    if args.pace == "area" and args.points:
        raise InputError("--pace area needs the part's surface: give --mesh, or --pace none")
    ensure_outside(args.out, [src, args.checkpoint], writes=PREDICT_FILES)
    formats = tuple(f.strip() for f in args.format.split(",") if f.strip()) if args.format else ()
    if formats:
        from paintnet.export import EXPORTERS

        bad = [f for f in formats if f not in EXPORTERS]
        if bad:
            raise InputError(f"unknown export format(s) {bad}; choose from {sorted(EXPORTERS)}")
    run_ = load_run(args.checkpoint, args.device, args.precision)
    opts = mesh_options(args)
    pace = None
    if args.mesh:
        from pathlib import Path

        from paintnet.io.mesh import load_mesh

        mesh = load_mesh(args.mesh, **opts)
        pred = predict_loaded_mesh(run_, mesh, Path(args.mesh).stem)
        if args.join is not None and args.pace != "none":
            pace = pace_surface(mesh)
    else:
        pred = predict_cloud(run_, args.points, units=opts["units"])
    files = write_prediction(
        args.out,
        pred,
        run_,
        join=args.join is not None,
        tau=args.tau,
        formats=formats,
        join_method=args.join or "auto",
        pace=pace,
    )
    note = " (centred on the cloud mean)" if args.points else ""
    print(f"{pred.segments.shape[0]} segments{note} -> {files[0]}")
    return 0
