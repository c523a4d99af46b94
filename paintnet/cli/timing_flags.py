"""The ``--timing`` flags of commands that write programs from files without time (join)."""

from __future__ import annotations

import argparse
import logging
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from paintnet.program import Timing

log = logging.getLogger(__name__)


def add_timing_arguments(p: argparse.ArgumentParser, default_sidecar: str) -> None:
    from paintnet.cli.options import positive_float

    t = p.add_argument_group("timing (stored in the sidecar JSON, as every program's)")
    t.add_argument(
        "--timing",
        choices=("constant-speed", "per-pose"),
        help="constant-speed (--gun-speed-mm-s) or per-pose (--seconds-per-pose between poses); "
        f"default: the --timing-from file's rule, else {default_sidecar}'s, else constant-speed",
    )
    t.add_argument(
        "--seconds-per-pose", type=positive_float, help="seconds between poses (per-pose)"
    )
    t.add_argument("--gun-speed-mm-s", type=positive_float, help="constant speed (default 400)")
    t.add_argument(
        "--timing-from",
        help=f'sidecar JSON whose "timing" key to use (default: {default_sidecar} next to the '
        "input, when there is one)",
    )


def timing_from_args(args: argparse.Namespace, beside: str | Path, default_sidecar: str) -> Timing:
    """The Timing the flags ask for; without flags, that of ``default_sidecar`` next to ``beside``."""
    import json

    from paintnet.program import choose_timing, read_timing

    source = args.timing_from
    if source is None and args.timing is None and args.seconds_per_pose is None:
        guess = Path(beside).parent / default_sidecar
        try:
            has = guess.is_file() and "timing" in json.loads(guess.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            has = False
        if has:
            source = str(guess)
            log.info("timing from %s", guess)
    return choose_timing(
        args.timing,
        args.seconds_per_pose,
        args.gun_speed_mm_s,
        read_timing(source) if source else None,
    )
