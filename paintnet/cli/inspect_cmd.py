"""``paintnet inspect PATH``: validate a mesh, trajectory, sample, category or dataset root."""

from __future__ import annotations

import argparse

HELP = (
    "validate a mesh, trajectory, sample folder, category folder or dataset root and summarise it"
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from paintnet.cli.options import add_units_argument, positive_int

    p.add_argument("path", help="file or folder to inspect")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    add_units_argument(p)
    p.add_argument(
        "--max-samples",
        type=positive_int,
        default=None,
        help="check at most this many samples per split",
    )


def run(args: argparse.Namespace) -> int:
    from paintnet.cli.options import mesh_options
    from paintnet.io.inspect import format_report, inspect_path, report_json

    rep = inspect_path(args.path, max_samples=args.max_samples, mesh_options=mesh_options(args))
    print(report_json(rep) if args.json else format_report(rep))
    return 0
