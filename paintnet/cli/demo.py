"""``paintnet demo``: the main job in one command."""

from __future__ import annotations

import argparse

HELP = "run the end-to-end demo (generate, train, plan, join, simulate, export, report)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="paintnet_demo", help="output folder")


def run(args: argparse.Namespace) -> int:
    print("paintnet demo: not yet available (it lands with the demo issue)")
    return 0
