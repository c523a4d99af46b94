"""``paintnet generate``: write a synthetic PaintNet dataset (parts + expert programs)."""

from __future__ import annotations

import argparse

from paintnet.conventions import CATEGORIES, SAMPLE_DT_S

HELP = (
    "generate a synthetic PaintNet dataset (cuboids, windows, shelves, containers; mixed CAD-like "
    "parts) in the real layout"
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from paintnet.cli.options import non_negative_int, positive_float, positive_int

    p.add_argument(
        "--category",
        required=True,
        choices=[*CATEGORIES, "mixed", "all"],
        help="category to generate; all: the paper's four (mixed only when named)",
    )
    p.add_argument(
        "--num-samples",
        type=positive_int,
        default=None,
        help="samples per category (default: the paper's 300/145/312/88; mixed 300)",
    )
    p.add_argument(
        "--seed",
        type=non_negative_int,
        default=0,
        help="dataset seed (each sample depends only on seed, category and index)",
    )
    p.add_argument(
        "--out", required=True, help="dataset root to write; samples go to OUT/<category>/"
    )
    p.add_argument(
        "--dt-s",
        type=positive_float,
        default=SAMPLE_DT_S,
        help="time between expert poses in s (default 0.004, as PaintNet); recorded in "
        "OUT/paintnet_generate.json, which training reads",
    )
    p.add_argument(
        "--workers",
        type=positive_int,
        default=1,
        help="processes building and writing samples (same bytes as with 1)",
    )
    p.add_argument(
        "--overwrite", action="store_true", help="replace an existing non-empty category folder"
    )


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from paintnet.synth.generate import DEFAULT_COUNTS, generate_dataset

    cats = list(CATEGORIES) if args.category == "all" else [args.category]
    all_stats = []
    for c in cats:
        n = DEFAULT_COUNTS[c] if args.num_samples is None else args.num_samples
        with tqdm(total=n, desc=c, unit="sample") as bar:
            all_stats.append(
                generate_dataset(
                    args.out,
                    c,
                    n,
                    seed=args.seed,
                    dt_s=args.dt_s,
                    overwrite=args.overwrite,
                    progress=bar.update,
                    workers=args.workers,
                )
            )
    for s in all_stats:
        print(s.summary())
    return 0
