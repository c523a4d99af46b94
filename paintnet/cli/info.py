"""``paintnet info``: versions, accelerators and optional components available here."""

from __future__ import annotations

import argparse

HELP = "show paintnet's version, the libraries it found and the compute devices"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print JSON")


def run(args: argparse.Namespace) -> int:
    import json

    from paintnet.info import collect_info

    info = collect_info()
    if args.json:
        print(json.dumps(info, indent=2))
    else:
        for k, v in info.items():
            print(f"{k}: {v}")
    return 0
