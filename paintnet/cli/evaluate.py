"""``paintnet evaluate``: PCD (and paint coverage) of a trained run on a dataset split."""

from __future__ import annotations

import argparse

HELP = (
    "evaluate a trained run on a split: per-part and mean PCD (at the run's L) and paint "
    "coverage under per-pose timing and at constant speed"
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from paintnet.cli.options import add_model_device_arguments, non_negative_float, positive_int

    p.add_argument(
        "--checkpoint",
        required=True,
        help="run folder (best.pt), checkpoint file or shipped model name (`paintnet models`)",
    )
    p.add_argument("--data", help="dataset root (default $PAINTNET_ROOT)")
    p.add_argument("--category", help="category folder(s), comma separated (default: the run's)")
    p.add_argument("--split", default="test", choices=("train", "test"))
    p.add_argument("--out", required=True, help="folder for metrics.json and metrics.md")
    cov = p.add_mutually_exclusive_group()
    cov.add_argument(
        "--coverage",
        dest="coverage",
        action="store_true",
        default=True,
        help="simulate paint coverage (the default)",
    )
    cov.add_argument(
        "--no-coverage", dest="coverage", action="store_false", help="PCD only (much faster)"
    )
    p.add_argument("--max-parts", type=positive_int, default=None, help="evaluate at most N parts")
    p.add_argument(
        "--join",
        choices=("tau", "masks"),
        default=None,
        help="score PC on the joined program (what predict --join writes: tau-concatenation, or "
        "the path masks of a --kind masks run) instead of each predicted segment as its own "
        "stroke (the default)",
    )
    p.add_argument(
        "--tau",
        type=non_negative_float,
        default=None,
        help="joining threshold of --join tau (default 0.15)",
    )
    p.add_argument(
        "--pace",
        choices=("area", "none"),
        default=None,
        help="with --join: space the joined poses as predict --join does ('area', the default: "
        "by the surface each stretch serves, same spray time) or keep the network's ('none')",
    )
    p.add_argument(
        "--strokes",
        action="store_true",
        help="also count joined strokes against the expert's (tau, and path masks for a "
        "--kind masks run) into strokes.json",
    )
    add_model_device_arguments(p)


def run(args: argparse.Namespace) -> int:
    from paintnet.errors import InputError
    from paintnet.eval.evaluate import (
        evaluate_run,
        simulated_coverage,
        summary_line,
        write_metrics,
    )
    from paintnet.io.atomic import ensure_outside
    from paintnet.io.layout import parse_categories, resolve_root

    if args.join is not None and not args.coverage:
        raise InputError("--join changes only the PC columns: it cannot go with --no-coverage")
    if args.tau is not None and args.join != "tau":
        raise InputError("--tau is the threshold of --join tau: give --join tau with it")
    if args.pace is not None and args.join is None:
        raise InputError("--pace spaces the joined program's poses: give --join with it")
    root = resolve_root(args.data)
    ensure_outside(args.out, [root])
    cats = parse_categories(args.category) if args.category else None
    m = evaluate_run(
        args.checkpoint,
        root,
        cats,
        args.split,
        coverage=simulated_coverage() if args.coverage else None,
        max_parts=args.max_parts,
        device=args.device,
        precision=args.precision,
        join=args.join,
        tau=args.tau,
        pace=args.pace,
    )
    files = write_metrics(args.out, m)
    print(summary_line(m, files[0]))
    if args.strokes:
        from paintnet.eval.strokes import stroke_counts, write_stroke_counts
        from paintnet.predict import load_run

        run_ = load_run(args.checkpoint, args.device, args.precision)
        counts = stroke_counts(run_, root, cats, args.split, max_parts=args.max_parts)
        path = write_stroke_counts(args.out, counts)
        for method, s in counts["summary"].items():
            print(
                f"strokes by {method}: {100 * s['exact_share']:.0f} % of parts have the expert's "
                f"count, mean |error| {s['mean_abs_error']:.2f} -> {path}"
            )
    return 0
