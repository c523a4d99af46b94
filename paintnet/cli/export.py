"""``paintnet export``: a trajectory.txt to PaintNet, CSV, JSON, ABB RAPID or KUKA KRL files."""

from __future__ import annotations

import argparse

HELP = "export a trajectory.txt as paintnet, csv, json, rapid (ABB) or krl (KUKA) files"


def add_arguments(p: argparse.ArgumentParser) -> None:
    from paintnet.cli.join import add_modifier_arguments
    from paintnet.cli.options import non_negative_float, positive_float
    from paintnet.conventions import GUN_SPEED_MM_S, STANDOFF_MM
    from paintnet.export import EXPORTERS

    p.add_argument("--trajectory", required=True, help="trajectory.txt (mm, degrees, strokeId)")
    p.add_argument(
        "--format",
        required=True,
        help=f"one of {', '.join(EXPORTERS)}; several comma-separated, or 'all' (then --out is a folder)",
    )
    p.add_argument("--out", required=True, help="output file (a folder for several formats)")
    g = p.add_argument_group("robot and gun")
    g.add_argument(
        "--gun-speed-mm-s",
        type=positive_float,
        help=f"constant painting speed (default {GUN_SPEED_MM_S})",
    )
    g.add_argument(
        "--travel-speed-mm-s",
        type=positive_float,
        help="gun-off speed (default: the timing's air speed, 1000)",
    )
    t = p.add_argument_group("timing (written into every format but paintnet)")
    t.add_argument(
        "--timing",
        choices=("constant-speed", "per-pose"),
        help="constant-speed (--gun-speed-mm-s) or per-pose (--seconds-per-pose between poses); "
        "default: the --timing-from file's rule, else constant-speed",
    )
    t.add_argument(
        "--seconds-per-pose", type=positive_float, help="seconds between poses (per-pose)"
    )
    t.add_argument(
        "--timing-from",
        help='sidecar JSON whose "timing" key to use (prediction.json, plan.json, ...)',
    )
    g.add_argument(
        "--standoff-mm", type=positive_float, default=STANDOFF_MM, help="nozzle to deposit point"
    )
    g.add_argument(
        "--clearance-mm",
        type=non_negative_float,
        help="approach/retract distance, 0 for none (default 100)",
    )
    g.add_argument(
        "--tool-axis", choices=("x", "z"), help="RAPID tool axis along the spray (default z)"
    )
    g.add_argument("--tool", help="RAPID tooldata name (default tPaintGun)")
    g.add_argument(
        "--gun-length-mm",
        type=positive_float,
        help="RAPID/KRL: declare the tool in the program (TCP this far along flange z); "
        "default: the controller's tooldata / TOOL_DATA",
    )
    g.add_argument(
        "--gun-angle-deg",
        type=non_negative_float,
        help="with --gun-length-mm: the gun head's angle, spray axis to body (default 0)",
    )
    g.add_argument("--wobj", help="RAPID wobjdata name (default wobjPart)")
    g.add_argument("--zone", help="RAPID zone within strokes (default z5)")
    add_modifier_arguments(p)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from paintnet.cli.join import modifiers_from_args
    from paintnet.errors import InputError
    from paintnet.export import EXPORTERS, export_program, export_programs, planned_files
    from paintnet.io.atomic import ensure_outside
    from paintnet.io.trajectory import read_trajectory
    from paintnet.program import carry_timing, choose_timing, read_timing

    formats = list(EXPORTERS) if args.format == "all" else args.format.split(",")
    unknown = [f for f in formats if f not in EXPORTERS]
    if unknown:
        raise InputError(f"unknown format(s) {unknown}; expected {sorted(EXPORTERS)} or 'all'")
    inputs = [x for x in (args.trajectory, args.timing_from) if x]
    ensure_outside(args.out, inputs, writes=[str(f) for f in planned_files(formats, args.out)])
    source = read_trajectory(args.trajectory)
    program = modifiers_from_args(args)(source)
    if program.num_poses == 0:
        raise InputError("no poses left to export after the stroke modifiers", args.trajectory)
    timing = choose_timing(
        args.timing,
        args.seconds_per_pose,
        args.gun_speed_mm_s,
        read_timing(args.timing_from) if args.timing_from else None,
    )
    timing = carry_timing(source, program, timing)  # resampled strokes keep their speed
    if args.gun_angle_deg is not None and args.gun_length_mm is None:
        raise InputError("--gun-angle-deg describes the tool --gun-length-mm declares: give both")
    options = {
        "timing": timing,
        "travel_speed_mm_s": args.travel_speed_mm_s,
        "standoff_mm": args.standoff_mm,
        "clearance_mm": args.clearance_mm,
        "tool_axis": args.tool_axis,
        "tool": args.tool,
        "gun_length_mm": args.gun_length_mm,
        "gun_angle_deg": args.gun_angle_deg,
        "wobj": args.wobj,
        "zone": args.zone,
    }
    if len(formats) == 1:
        files = export_program(program, formats[0], Path(args.out), **options)
    else:
        files = export_programs(program, Path(args.out), formats, **options)
    for f in files:
        print(f)
    return 0
