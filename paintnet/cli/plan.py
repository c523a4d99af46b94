"""``paintnet plan``: a sketch (learned, or a ``trajectory.txt``) made into a program that paints
the whole part."""

from __future__ import annotations

import argparse

HELP = (
    "plan a program that paints the whole part: sketch (learned or given), surface-true strokes, "
    "coverage completion, order, timing, report"
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from paintnet.cli.options import (
        add_units_argument,
        float_in,
        non_negative_float,
        non_negative_int,
        positive_int,
    )
    from paintnet.cli.options import positive_float as pos
    from paintnet.plan.cell import CELLS, CellConfig
    from paintnet.plan.clearance import ClearanceConfig
    from paintnet.plan.complete import CompleteConfig
    from paintnet.plan.refine import RefineConfig

    c, r, k, cc = CompleteConfig(), RefineConfig(), ClearanceConfig(), CellConfig()
    p.add_argument(
        "--checkpoint",
        help="the sketch's model: a run folder, a checkpoint file or a shipped model's name "
        "(`paintnet models`); with none of --checkpoint, --sketch, --no-sketch: the shipped "
        "`default`",
    )
    p.add_argument(
        "--sketch",
        metavar="TRAJECTORY.txt",
        help="a PaintNet trajectory.txt of this part as the sketch instead of a model (an "
        "expert's program, an earlier plan, a hand-edited one)",
    )
    p.add_argument(
        "--mesh",
        required=True,
        nargs="+",
        metavar="MESH",
        help="part mesh (OBJ, PLY, STL, STEP; mm unless --units); several files, a folder (its "
        "mesh files) or a quoted glob ('parts/**/*.stl') plan a catalogue: OUT/<part>/ per part "
        "plus OUT/summary.csv and summary.md, one row per part; a part that fails is a row with "
        "its error and the others go on; exit status 1 when any part failed",
    )
    add_units_argument(p)
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument(
        "--workers",
        type=positive_int,
        default=None,
        help="catalogue: plan this many parts at a time in local processes (default 1; with "
        "--ray local: the local Ray instance's CPUs, default all cores); same files as one",
    )
    p.add_argument(
        "--ray",
        metavar="ADDRESS|local",
        help="catalogue: plan the parts as Ray tasks, on a Ray instance started here (local) or "
        "on the cluster at ADDRESS (its nodes must read the mesh paths); the cluster extra",
    )
    p.add_argument("--reference", help="expert trajectory.txt of the part: adds PC figures")
    p.add_argument(
        "--target-film-um", type=pos, default=c.target_film_um, help="film to reach (µm)"
    )
    p.add_argument(
        "--max-added-passes",
        type=non_negative_int,
        default=c.max_added_passes,
        help="most passes completion may add",
    )
    p.add_argument("--keep-out", help="JSON file of boxes and/or face indices to leave unpainted")
    p.add_argument(
        "--format", default="", help="also export: comma-separated paintnet,csv,json,rapid,krl"
    )
    p.add_argument(
        "--min-speed-mm-s", type=pos, default=c.min_speed_mm_s, help="slowest stroke speed"
    )
    p.add_argument(
        "--max-speed-mm-s", type=pos, default=c.max_speed_mm_s, help="fastest stroke speed"
    )
    p.add_argument(
        "--level-time-slack",
        type=float_in(0, 1),
        default=c.level_time_slack,
        help="levelling after the speed LP: at most this share more spray time for a more even "
        "film (0: off; docs/PLANNING.md)",
    )
    p.add_argument(
        "--max-tilt-deg",
        type=float_in(0, 90, low_open=True),
        default=r.max_tilt_deg,
        help="gun tilt limit",
    )
    p.add_argument(
        "--nozzle-clearance-mm",
        type=non_negative_float,
        default=k.nozzle_clearance_mm,
        help="least distance from the nozzle to any surface of the part (0: only the standoff "
        "segment is checked)",
    )
    p.add_argument(
        "--gun-length-mm",
        type=non_negative_float,
        default=k.gun_length_mm,
        help="also keep a straight gun body this long behind the nozzle clear (0: off)",
    )
    p.add_argument("--gun-radius-mm", type=pos, default=k.gun_radius_mm, help="its radius")
    p.add_argument("--tau", type=pos, default=0.15, help="segment joining threshold τ")
    p.add_argument(
        "--seed-passes",
        action="store_true",
        help="also offer level passes over the whole part in the first round, so the speed LP "
        "may replace sketch strokes where they are cheaper (off: the sketch is edited, not "
        "replaced; on for a poor sketch: the demo's film CV 0.30 -> 0.21, docs/PLANNING.md)",
    )
    p.add_argument(
        "--no-sketch", action="store_true", help="ignore the model: completion plans everything"
    )
    p.add_argument("--no-baseline", action="store_true", help="skip the raster baseline")
    p.add_argument("--no-report", action="store_true", help="skip report.html (pictures)")
    p.add_argument(
        "--cell",
        choices=CELLS,
        default="none",
        help="check the program on a robot cell and re-plan around the poses that fail "
        "(reach, joint limits, collisions; the robot extra; minutes): 'robot' one robot on an "
        "automatically placed base, 'hanger' one robot and the part on a rotary hanger, 'auto' "
        "the hanger for a part sprayed all round, else one robot (default none); plan.json "
        "'reach' is the check of the written program, as paintnet reach gives it",
    )
    p.add_argument(
        "--robot",
        default=cc.robot,
        help="with --cell: built-in robot (irb6640, kr16), a DH table .json or a .urdf",
    )
    p.add_argument(
        "--stations",
        type=non_negative_int,
        default=cc.stations,
        help="with --cell: hanger angles or robot placements (default 0: 4 with the hanger, 1 "
        "with one robot)",
    )
    p.add_argument(
        "--follow-joints",
        action="store_true",
        help="with --cell: slow the intervals the robot's joints cannot follow to what they can "
        "(off: the robot's cycle counts them at the joints' time; on, the film floods where the "
        "wrist turns, docs/REACH.md)",
    )
    p.add_argument(
        "--cell-rounds",
        type=non_negative_int,
        default=cc.rounds,
        help="with --cell: re-plans while poses fail (0: check only)",
    )
    p.add_argument("--device", default="cpu", help="device for the model (cpu, cuda, auto)")
    p.add_argument("--no-progress", action="store_true", help="no per-stage progress lines")


def run(args: argparse.Namespace) -> int:
    from paintnet.errors import InputError
    from paintnet.export import EXPORTERS
    from paintnet.plan.batch import is_catalogue

    if args.sketch and args.checkpoint:
        raise InputError("give --sketch TRAJECTORY.txt or --checkpoint RUN, not both")
    if args.sketch and args.no_sketch:
        raise InputError("--sketch and --no-sketch contradict each other; give one")
    if not args.checkpoint and not args.sketch and not args.no_sketch:
        _use_default_model(args)
    formats = tuple(f.strip() for f in args.format.split(",") if f.strip())
    bad = sorted(set(formats) - set(EXPORTERS))
    if bad:
        raise InputError(f"unknown export format(s) {bad}; use {sorted(EXPORTERS)}")
    meshes = args.mesh if isinstance(args.mesh, list) else [args.mesh]
    if is_catalogue(meshes):
        return _run_catalogue(args, meshes)
    if args.ray:
        raise InputError("--ray plans a catalogue: give several meshes, a folder or a glob")
    args.mesh = meshes[0]
    _plan_one(args, formats)
    return 0


def _use_default_model(args: argparse.Namespace) -> None:
    """No sketch source given: the shipped default model sketches, said in one line."""
    import sys

    from paintnet.errors import InputError
    from paintnet.model.shipped import DEFAULT, read_registry

    models, default = read_registry()
    if default is None:
        raise InputError(
            "no shipped model is installed: give --checkpoint RUN, --sketch TRAJECTORY.txt, "
            "or --no-sketch"
        )
    args.checkpoint = DEFAULT
    if not args.no_progress:
        print(
            f"plan: sketching with the shipped model {default!r} ({models[default].summary}; "
            f"`paintnet models`, docs/MODELS.md); --checkpoint, --sketch or --no-sketch "
            "choose otherwise",
            file=sys.stderr,
            flush=True,
        )


def _plan_one(
    args: argparse.Namespace, formats: tuple[str, ...], catalogue: bool = False
) -> tuple[dict, dict]:
    """Plan the part ``args.mesh`` into ``args.out``; returns plan.json and seconds per stage.
    ``catalogue``: quiet, and no wall-clock seconds in the part's files."""
    import sys
    import time
    from dataclasses import replace
    from pathlib import Path

    from paintnet.cli.options import mesh_options
    from paintnet.io.atomic import ensure_outside
    from paintnet.io.mesh import load_mesh
    from paintnet.io.trajectory import read_trajectory
    from paintnet.plan.cell import CellConfig
    from paintnet.plan.clearance import ClearanceConfig
    from paintnet.plan.complete import CompleteConfig
    from paintnet.plan.keepout import load_keepout
    from paintnet.plan.pipeline import PlanConfig, plan_part
    from paintnet.plan.refine import RefineConfig
    from paintnet.plan.report import write_plan
    from paintnet.plan.sketch import check_sketch_near_part
    from paintnet.sim import SprayParams

    out = Path(args.out)
    inputs_given = [f for f in (args.mesh, args.reference, args.keep_out, args.sketch) if f]
    ensure_outside(out, inputs_given, writes=("trajectory.txt", "plan.json", "report.html"))
    cfg = PlanConfig(
        tau=args.tau,
        refine=RefineConfig(max_tilt_deg=args.max_tilt_deg),
        complete=CompleteConfig(
            target_film_um=args.target_film_um,
            max_added_passes=args.max_added_passes,
            min_speed_mm_s=args.min_speed_mm_s,
            max_speed_mm_s=args.max_speed_mm_s,
            level_time_slack=args.level_time_slack,
            seed_passes=args.seed_passes,
        ),
        clearance=ClearanceConfig(
            nozzle_clearance_mm=args.nozzle_clearance_mm,
            gun_length_mm=args.gun_length_mm,
            gun_radius_mm=args.gun_radius_mm,
        ),
        use_sketch=not args.no_sketch,
        baseline=not args.no_baseline,
        cell=CellConfig(
            cell=args.cell,
            robot=args.robot,
            stations=args.stations,
            rounds=args.cell_rounds,
            follow_joints=args.follow_joints,
        ),
    )
    t0 = time.perf_counter()

    def say(msg: str) -> None:
        if not (args.no_progress or catalogue):
            print(f"[{time.perf_counter() - t0:5.1f} s] {msg}", file=sys.stderr, flush=True)

    sketch = read_trajectory(args.sketch) if args.sketch else None  # a bad file fails first
    mesh = load_mesh(args.mesh, **mesh_options(args))
    if sketch is not None:
        check_sketch_near_part(sketch, mesh, args.sketch)
    keepout = load_keepout(args.keep_out, len(mesh.faces)) if args.keep_out else None
    reference = read_trajectory(args.reference) if args.reference else None
    run_ = None
    if args.checkpoint and not args.no_sketch:
        from paintnet.predict import load_run

        run_ = load_run(args.checkpoint, device=args.device)
    params = replace(SprayParams(), target_film_um=args.target_film_um)
    result = plan_part(
        mesh,
        run_,
        Path(args.mesh).stem,
        cfg,
        params,
        keepout,
        reference,
        sketch=sketch,
        progress=say,
    )
    inputs = {
        k: str(Path(v).resolve())
        for k, v in {
            "mesh": args.mesh,
            "checkpoint": run_.checkpoint if run_ is not None else None,
            "sketch": args.sketch,
            "reference": args.reference,
            "keep_out": args.keep_out,
        }.items()
        if v
    }
    if run_ is not None and run_.source is not None and run_.source.kind == "shipped":
        inputs["shipped_model"] = run_.source.given
    if not args.no_report:
        say("report: drawing pictures")
    payload = write_plan(
        out,
        result,
        cfg,
        params,
        inputs,
        formats,
        report=not args.no_report,
        mesh=mesh,
        seconds=not catalogue,
    )
    if catalogue:
        return payload, result.seconds
    f = payload["final"]
    print(
        f"plan: {f['strokes']} strokes ({payload['added_passes']} added), "
        f"{f['paintable_above_target_percent']:.2f} % of the paintable area at >= "
        f"{args.target_film_um:g} µm, film CV {f['film_cv']:.3f}, cycle {f['cycle_time_s']:.1f} s "
        f"-> {out}"
    )
    return payload, result.seconds


def _plan_part(
    args: argparse.Namespace, formats: tuple[str, ...], mesh: str, out: object
) -> tuple[dict, dict]:
    """One part of a catalogue (a task of :func:`paintnet.plan.batch.plan_catalogue`)."""
    from copy import copy

    one = copy(args)
    one.mesh, one.out = mesh, str(out)
    return _plan_one(one, formats, catalogue=True)


def _run_catalogue(args: argparse.Namespace, meshes: list[str]) -> int:
    """Several parts: one folder each under ``--out``, ``summary.csv`` and ``summary.md``."""
    import logging
    import sys
    from functools import partial
    from pathlib import Path

    from paintnet.errors import InputError
    from paintnet.io.atomic import ensure_outside
    from paintnet.parallel import Backend
    from paintnet.plan.batch import SUMMARY_FILES, expand_meshes, part_names, plan_catalogue

    for flag, value in (("--sketch", args.sketch), ("--reference", args.reference)):
        if value:
            raise InputError(f"{flag} is one part's program; a catalogue of parts cannot take it")
    backend = Backend(workers=args.workers, ray=args.ray)
    parts = expand_meshes(meshes)
    out = Path(args.out)
    inputs = [*parts, *(f for f in (args.keep_out, args.checkpoint) if f and Path(f).exists())]
    ensure_outside(out, inputs, writes=SUMMARY_FILES)
    for name in part_names(parts):
        ensure_outside(out / name, inputs, writes=("trajectory.txt", "plan.json", "report.html"))
    formats = tuple(f.strip() for f in args.format.split(",") if f.strip())

    def say(msg: str) -> None:
        if not args.no_progress:
            print(msg, file=sys.stderr, flush=True)

    say(f"plan: {len(parts)} parts on {backend.describe()}")
    pn = logging.getLogger("paintnet")
    level = pn.level
    if not getattr(args, "verbose", 0) and pn.getEffectiveLevel() < logging.WARNING:
        pn.setLevel(logging.WARNING)  # one progress line per part, not each part's info lines
    try:
        rows = plan_catalogue(parts, out, partial(_plan_part, args, formats), backend, say)
    finally:
        pn.setLevel(level)
    failed = sum(not r.ok for r in rows)
    print(
        f"plan: {len(rows) - failed} of {len(rows)} parts planned, {failed} failed -> "
        f"{out / 'summary.csv'}, {out / 'summary.md'}"
    )
    return 1 if failed else 0
