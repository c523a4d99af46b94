"""``paintnet models``: the trained models that come with paintnet and their held-out figures."""

from __future__ import annotations

import argparse

HELP = "list the shipped models (--checkpoint NAME, or `default`), their files and figures"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print the registry entries as JSON")
    p.add_argument(
        "--check", action="store_true", help="also check each model file's SHA-256 (exit 2 if bad)"
    )


def run(args: argparse.Namespace) -> int:
    import json
    from dataclasses import asdict

    from paintnet.model.shipped import describe, read_registry, verified_file

    models, default = read_registry()
    if args.check:
        for m in models.values():
            verified_file(m)  # an InputError: one line, exit 2
    if args.json:
        entries = {n: {**asdict(m), "file": str(m.file)} for n, m in models.items()}
        print(json.dumps({"default": default, "models": entries}, indent=2))
    else:
        print("\n".join(describe(models, default)))
    return 0
