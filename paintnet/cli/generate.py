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
        default=None,
        help="processes building samples (default 1; with --ray local: the local Ray "
        "instance's CPUs, default all cores); same bytes as with 1",
    )
    p.add_argument(
        "--ray",
        metavar="ADDRESS|local",
        help="build the samples as Ray tasks on a Ray instance started here (local) or on the "
        "cluster at ADDRESS; this process writes them (same bytes; the cluster extra)",
    )
    p.add_argument(
        "--overwrite", action="store_true", help="replace an existing non-empty category folder"
    )


def run(args: argparse.Namespace) -> int:
    import contextlib

    from paintnet.parallel import ray_session

    cats = list(CATEGORIES) if args.category == "all" else [args.category]
    all_stats = []
    with contextlib.ExitStack() as stack:
        if args.ray:  # one Ray instance or connection for every category
            stack.enter_context(ray_session(args.ray, args.workers))
        for c in cats:
            all_stats.append(_generate(args, c))
    for s in all_stats:
        print(s.summary())
    return 0


def _generate(args: argparse.Namespace, category: str):  # -> CategoryStats
    from tqdm import tqdm

    from paintnet.synth.generate import DEFAULT_COUNTS, generate_dataset

    n = DEFAULT_COUNTS[category] if args.num_samples is None else args.num_samples
    with tqdm(total=n, desc=category, unit="sample") as bar:
        return generate_dataset(
            args.out,
            category,
            n,
            seed=args.seed,
            dt_s=args.dt_s,
            overwrite=args.overwrite,
            progress=bar.update,
            workers=args.workers if args.ray else (args.workers or 1),
            ray=args.ray,
        )
