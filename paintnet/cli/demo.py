"""``paintnet demo``: the main job in one command."""

from __future__ import annotations

import argparse

HELP = (
    "end-to-end demo: generate synthetic parts, train, plan held-out parts, join strokes, "
    "simulate coverage vs expert and raster baseline, export programs, write a report"
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from paintnet.cli.options import (
        int_at_least,
        non_negative_float,
        non_negative_int,
        positive_int,
    )

    p.add_argument("--out", default="paintnet_demo", help="output folder (default: %(default)s)")
    p.add_argument(
        "--category", default="cuboids", help="synthetic category (default: %(default)s)"
    )
    p.add_argument(
        "--budget", default="default", choices=["default", "tiny"], help="how much to do"
    )
    p.add_argument("--seed", type=non_negative_int, default=0)
    p.add_argument(
        "--num-samples", type=int_at_least(5), default=None, help="parts to generate (>= 5)"
    )
    p.add_argument("--epochs", type=positive_int, default=None, help="training epochs")
    p.add_argument("--tau", type=non_negative_float, default=0.15, help="concatenation threshold τ")


def run(args: argparse.Namespace) -> int:
    from paintnet.demo.pipeline import DemoConfig, run_demo

    cfg = DemoConfig(
        out=args.out,
        category=args.category,
        budget=args.budget,
        seed=args.seed,
        num_samples=args.num_samples,
        epochs=args.epochs,
        tau=args.tau,
    )
    res = run_demo(cfg, say=lambda m: print(m, flush=True))
    print(f"paintnet demo: done in {res['seconds']:.0f} s; open {res['report_html']}")
    return 0
