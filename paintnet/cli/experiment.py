"""``paintnet experiment``: reproduce one of the paper's studies (or all) at a chosen budget."""

from __future__ import annotations

import argparse

from paintnet.experiments import STUDIES

HELP = (
    "reproduce the paper's studies (segments, concatenation, joint, few-shot, convergence, lambda)"
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from paintnet.cli.options import positive_int

    p.add_argument(
        "name",
        nargs="+",
        choices=[*STUDIES, "all"],
        metavar="NAME",
        help=f"study to run: {', '.join(STUDIES)}, or all",
    )
    p.add_argument(
        "--data",
        default=None,
        help="dataset root (PaintNet layout); omitted: generate synthetic data into OUT/data first",
    )
    p.add_argument("--budget", default="cpu", help="tiny | cpu | paper (default: cpu)")
    p.add_argument(
        "--out",
        default="paintnet_experiments",
        help="output folder (runs are shared between studies and skipped when already done)",
    )
    p.add_argument(
        "--categories",
        nargs="+",
        default=None,
        help="category folders in the paper's order (e.g. cuboids-v1 windows-v1 ...)",
    )
    p.add_argument("--epochs", type=positive_int, default=None, help="override the budget's epochs")
    p.add_argument(
        "--repetitions",
        type=positive_int,
        default=None,
        help="override the budget's repetitions (few-shot, convergence)",
    )
    p.add_argument(
        "--head-init",
        choices=["default", "template"],
        default=None,
        help="override the budget's output-layer initialisation (see paintnet train)",
    )
    p.add_argument("--device", default="auto", help="auto | cpu | cuda[:N]")


def run(args: argparse.Namespace) -> int:
    from paintnet.experiments.budget import get_budget
    from paintnet.experiments.session import open_experiment, run_studies

    cats = None
    if args.categories:
        cats = [c for item in args.categories for c in item.split(",") if c]
    budget = get_budget(
        args.budget, epochs=args.epochs, repetitions=args.repetitions, head_init=args.head_init
    )
    exp = open_experiment(args.out, budget, args.data, cats, args.device)
    names = ["all"] if "all" in args.name else list(dict.fromkeys(args.name))
    results = run_studies(exp, names)
    skipped = 0
    for n, res in results.items():
        if "skipped" in res:
            skipped += 1
            print(f"{n}: skipped ({res['skipped']})")
        else:
            print(f"{n}: {exp.out_dir / n / 'results.md'}")
    print(f"summary: {exp.out_dir / 'RESULTS.md'}")
    return 1 if skipped else 0
