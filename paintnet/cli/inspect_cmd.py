"""``paintnet inspect PATH``: validate a mesh, trajectory, sample, category or dataset root."""

from __future__ import annotations

import argparse

HELP = "validate a mesh, trajectory, sample folder, category folder or dataset root and summarise it"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("path", help="file or folder to inspect")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.add_argument(
        "--max-samples", type=int, default=None, help="check at most this many samples per split"
    )


def run(args: argparse.Namespace) -> int:
    from paintnet.io.inspect import format_report, inspect_path, report_json

    rep = inspect_path(args.path, max_samples=args.max_samples)
    print(report_json(rep) if args.json else format_report(rep))
    return 0
