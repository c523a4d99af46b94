"""``paintnet simulate``: film thickness and coverage of a program on a part (open simulator)."""

from __future__ import annotations

import argparse
import json
import logging

log = logging.getLogger(__name__)

HELP = "simulate spray painting of a trajectory on a mesh; write film thickness and coverage"


def add_arguments(p: argparse.ArgumentParser) -> None:
    from paintnet.cli.fields import add_config_arguments
    from paintnet.cli.options import add_units_argument
    from paintnet.cli.options import positive_float as pos
    from paintnet.sim.params import SprayParams

    p.add_argument("--mesh", required=True, help="part mesh (OBJ, PLY, STL, STEP)")
    add_units_argument(p)
    p.add_argument("--trajectory", required=True, help="trajectory.txt to simulate")
    p.add_argument("--reference", help="reference (expert) trajectory.txt: enables PC")
    p.add_argument("--out", required=True, help="output folder (not inside an input folder)")
    p.add_argument("--params", help="JSON file of SprayParams fields (flags below override it)")
    g = p.add_argument_group("spray gun (default: the --params file's value, else the one shown)")
    params = add_config_arguments(g, SprayParams, show_defaults=True)
    p.set_defaults(param_keys=tuple(params))
    t = p.add_argument_group("timing (how fast the gun moves along each stroke)")
    t.add_argument(
        "--timing",
        choices=("constant-speed", "per-pose"),
        help="constant-speed: every stroke at --gun-speed-mm-s (default for files without "
        "time); per-pose: --seconds-per-pose between consecutive poses, so pose spacing "
        "carries the speed (PaintNet data is resampled uniformly in time). Default: the "
        "--timing-from file's rule, else constant-speed",
    )
    t.add_argument("--seconds-per-pose", type=pos, help="seconds between poses (per-pose)")
    t.add_argument(
        "--timing-from",
        help='sidecar JSON whose "timing" key to use (prediction.json, plan.json, ...)',
    )
    t.add_argument(
        "--reference-timing",
        choices=("constant-speed", "per-pose"),
        help="how the --reference program runs (default: the same rule as the program, per-pose "
        "for a per-stroke-speed program; per-pose uses --reference-seconds-per-pose)",
    )
    t.add_argument(
        "--reference-seconds-per-pose",
        type=pos,
        help="default: the interval the reference's dataset records (paintnet_generate.json), "
        "else 0.004, PaintNet's 4 ms",
    )
    p.add_argument("--no-png", action="store_true", help="skip coverage.png")


SIM_FILES = (
    "report.json",
    "thickness.npy",
    "thickness_eval.npy",
    "reference_thickness.npy",
    "reference_thickness_eval.npy",
    "coverage.ply",
    "coverage.png",
)
"""What ``paintnet simulate`` writes into ``--out`` (none of them may be an input file)."""


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from paintnet.cli.fields import given_values
    from paintnet.cli.options import mesh_options
    from paintnet.conventions import SAMPLE_DT_S
    from paintnet.errors import InputError
    from paintnet.io.atomic import ensure_outside
    from paintnet.io.generated import recorded_dt_s_of_trajectory
    from paintnet.io.mesh import load_mesh
    from paintnet.io.trajectory import read_trajectory
    from paintnet.program import choose_timing, read_timing
    from paintnet.sim import SprayParams, simulate_part
    from paintnet.viz.sim_report import write_report

    inputs = [
        x for x in (args.mesh, args.trajectory, args.reference, args.params, args.timing_from) if x
    ]
    ensure_outside(args.out, inputs, writes=SIM_FILES)
    values: dict[str, object] = {}
    if args.params:
        try:
            values = json.loads(Path(args.params).read_text(encoding="utf-8"))
        except (OSError, ValueError) as e:
            raise InputError(f"cannot read spray parameters ({e})", args.params) from None
        if not isinstance(values, dict):
            raise InputError("spray parameters must be a JSON object", args.params)
    values.update(given_values(args, args.param_keys))
    mesh = load_mesh(args.mesh, **mesh_options(args))
    if "two_sided" not in values and mesh.metadata["paintnet"]["mesh_check"].two_sided:
        values["two_sided"] = True  # the repair report says face orientation can't be trusted
    params = SprayParams.from_dict(values)
    program = read_trajectory(args.trajectory)
    reference = read_trajectory(args.reference) if args.reference else None
    timing = choose_timing(
        args.timing,
        args.seconds_per_pose,
        args.gun_speed_mm_s,
        read_timing(args.timing_from) if args.timing_from else None,
        params.gun_speed_mm_s,
    )
    ref_timing = None
    if reference is not None:
        # A reference is a plain trajectory file: it can run at constant speed or per pose, but
        # per-stroke speeds exist only in a sidecar, so a planned program's reference runs per
        # pose at PaintNet's recording interval unless told otherwise.
        ref_rule = args.reference_timing or (
            "per-pose" if timing.rule in ("per-stroke-speed", "per-pose-speed") else timing.rule
        )
        ref_dt = args.reference_seconds_per_pose
        if ref_rule == "per-pose" and ref_dt is None:
            recorded = recorded_dt_s_of_trajectory(args.reference)
            ref_dt = SAMPLE_DT_S if recorded is None else recorded[0]
            if recorded is not None:
                log.info("reference poses recorded every %g s (%s)", *recorded)
        ref_timing = choose_timing(ref_rule, ref_dt, params.gun_speed_mm_s)
    result = simulate_part(mesh, program, reference, params, timing, ref_timing)
    files = {
        "mesh": args.mesh,
        "trajectory": args.trajectory,
        "reference": args.reference,
        "timing_from": args.timing_from,
    }
    report = write_report(
        args.out, result, {k: str(v) for k, v in files.items() if v}, png=not args.no_png
    )
    keys = (
        "timing",
        "spray_time_s",
        "pc_percent",
        "pc_area_percent",
        "mean_film_um",
        "film_cv",
        "overspray_percent",
    )
    print(json.dumps({k: report.get(k) for k in keys}))
    return 0
