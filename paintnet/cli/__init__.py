"""The ``paintnet`` command line: one console script, one module per subcommand.

Each subcommand module exposes ``HELP`` (one line), ``add_arguments(parser)`` and
``run(args) -> int``; it parses options and calls library functions, holding no logic of its own.
Bad inputs surface as :class:`paintnet.errors.PaintNetError`, printed here as one line with a
non-zero exit.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Sequence

from paintnet import __version__
from paintnet.errors import PaintNetError

# Subcommand name -> module under paintnet.cli. Add new commands here.
COMMANDS: dict[str, str] = {
    "info": "info",
    "inspect": "inspect_cmd",
    "demo": "demo",
    "generate": "generate",
    "simulate": "simulate",
    "plan-raster": "plan_raster",
    "plan": "plan",
    "join": "join",
    "export": "export",
    "reach": "reach",
    "view": "view",
    "train": "train",
    "evaluate": "evaluate",
    "predict": "predict",
    "models": "models",
    "experiment": "experiment",
}

EXIT_INPUT_ERROR = 2


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error (the flag, the rule, where to look) instead of the usage."""

    def error(self, message: str):  # never returns
        self.exit(EXIT_INPUT_ERROR, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="paintnet",
        description="Learned spray-painting path planning (PaintNet): data, training, "
        "simulation, strokes and robot programs.",
    )
    parser.add_argument("--version", action="version", version=f"paintnet {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output")
    parser.add_argument("-q", "--quiet", action="store_true", help="only errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module in COMMANDS.items():
        mod = importlib.import_module(f"paintnet.cli.{module}")
        p = sub.add_parser(name, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def configure_logging(verbose: int, quiet: bool) -> None:
    level = logging.ERROR if quiet else (logging.DEBUG if verbose > 1 else logging.INFO)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s", force=True)
    if verbose < 2:
        for noisy in ("trimesh", "matplotlib", "PIL", "numba"):
            logging.getLogger(noisy).setLevel(logging.WARNING)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # a bad flag (argparse printed one line), --help, --version
        return e.code if isinstance(e.code, int) else EXIT_INPUT_ERROR
    if not getattr(args, "_run", None):
        parser.print_help()
        return 1
    configure_logging(args.verbose, args.quiet)
    try:
        return int(args._run(args) or 0)
    except PaintNetError as e:
        print(f"paintnet {args.command}: error: {e}", file=sys.stderr)
        return EXIT_INPUT_ERROR
    except KeyboardInterrupt:
        print(f"paintnet {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `paintnet inspect ... | head`: the reader left, nothing is wrong
        _silence_stdout()
        return 0


def _silence_stdout() -> None:
    """Point stdout at /dev/null so the interpreter's final flush does not fail again."""
    import contextlib
    import os

    with contextlib.suppress(OSError, ValueError):
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())


if __name__ == "__main__":
    sys.exit(main())
