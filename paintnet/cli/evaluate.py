"""``paintnet evaluate``: PCD (and paint coverage) of a trained run on a dataset split."""

from __future__ import annotations

import argparse

HELP = (
    "evaluate a trained run on a split: per-part and mean PCD (at the run's L) and paint "
    "coverage under per-pose timing and at constant speed"
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from paintnet.cli.options import positive_int

    p.add_argument("--checkpoint", required=True, help="run folder (best.pt) or checkpoint file")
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
    p.add_argument("--device", default="auto", help="auto (CUDA when available), cpu, cuda")
    p.add_argument("--precision", default="auto", help="auto, fp32 or bf16")


def run(args: argparse.Namespace) -> int:
    from paintnet.eval.evaluate import (
        evaluate_run,
        simulated_coverage,
        summary_line,
        write_metrics,
    )
    from paintnet.io.atomic import ensure_outside
    from paintnet.io.layout import parse_categories, resolve_root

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
    )
    files = write_metrics(args.out, m)
    print(summary_line(m, files[0]))
    return 0
