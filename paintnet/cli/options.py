"""Valid ranges of command-line numbers, and the mesh-reading flags every command shares.

Each range helper is a plain argparse ``type=`` callable: it turns the string into a number or
raises :class:`argparse.ArgumentTypeError`, so argparse prints one line naming the flag and exits
2 before any work starts. They are ordinary module-level objects so that anything building flags
(e.g. from config dataclass fields, via ``field(metadata={"type": positive_float})``) can reuse
them; NaN and infinity are refused everywhere.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from typing import Any

UNITS = ("mm", "cm", "m", "in", "auto")
"""Length units a mesh or cloud file may be in (``auto``: chosen from the part's size)."""


def _number(text: str, kind: type) -> float | int:
    try:
        value = kind(text)
    except (TypeError, ValueError):
        what = "an integer" if kind is int else "a number"
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
    if kind is float and not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


@dataclass(frozen=True)
class Range:
    """An argparse ``type=``: a number (``int`` or ``float``) within optional bounds.

    ``low_open``/``high_open`` exclude the bound itself. ``str(Range)`` reads like the rule
    ("a number > 0", "a number in [0, 1)"), which is what the one-line error message says.
    """

    kind: type = float
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False

    def __call__(self, text: str) -> float | int:
        value = _number(text, self.kind)
        if not self.contains(value):
            raise argparse.ArgumentTypeError(f"must be {self}, got {text}")
        return value

    def contains(self, value: float) -> bool:
        if self.low is not None and (value <= self.low if self.low_open else value < self.low):
            return False
        return not (
            self.high is not None and (value >= self.high if self.high_open else value > self.high)
        )

    def __str__(self) -> str:
        what = "an integer" if self.kind is int else "a number"
        if self.low is not None and self.high is not None:
            lo, hi = "(" if self.low_open else "[", ")" if self.high_open else "]"
            return f"{what} in {lo}{self.low:g}, {self.high:g}{hi}"
        if self.low is not None:
            return f"{what} {'>' if self.low_open else '>='} {self.low:g}"
        if self.high is not None:
            return f"{what} {'<' if self.high_open else '<='} {self.high:g}"
        return what

    @property
    def __name__(self) -> str:  # argparse names the type in some messages
        return str(self)


positive_float = Range(float, 0.0, low_open=True)
non_negative_float = Range(float, 0.0)
positive_int = Range(int, 1)
non_negative_int = Range(int, 0)
fraction = Range(float, 0.0, 1.0)
"""A share in [0, 1]."""
fraction_below_one = Range(float, 0.0, 1.0, high_open=True)
"""A share in [0, 1): an overlap, a dropout, a held-out share that must leave something."""
positive_fraction = Range(float, 0.0, 1.0, low_open=True)
"""A share in (0, 1]: a part of the data that must not be empty."""
percent = Range(float, 0.0, 100.0)


def int_at_least(n: int) -> Range:
    """Integers >= ``n``."""
    return Range(int, n)


def float_at_least(x: float) -> Range:
    """Numbers >= ``x``."""
    return Range(float, x)


def float_in(low: float, high: float, low_open: bool = False, high_open: bool = False) -> Range:
    """Numbers between ``low`` and ``high`` (bounds included unless ``*_open``)."""
    return Range(float, low, high, low_open, high_open)


def add_units_argument(parser: argparse.ArgumentParser | Any) -> None:
    """``--units`` (the file's length unit) and ``--strict-mesh`` for a command reading a part."""
    parser.add_argument(
        "--units",
        choices=UNITS,
        default="auto",
        help="length unit of the mesh/cloud file; auto (default) picks mm, cm, m or in from the "
        "part's size and logs its choice. Programs are always written in mm in the part's frame",
    )
    parser.add_argument(
        "--strict-mesh",
        action="store_true",
        help="refuse non-manifold meshes instead of using them with a warning",
    )


def add_model_device_arguments(parser: argparse.ArgumentParser | Any) -> None:
    """``--device`` and ``--precision`` for a command that runs a trained model."""
    parser.add_argument("--device", default="auto", help="auto (CUDA when available), cpu, cuda")
    parser.add_argument("--precision", default="auto", help="auto, fp32 or bf16")


def mesh_options(args: argparse.Namespace) -> dict[str, Any]:
    """The keyword arguments of :func:`paintnet.io.mesh.load_mesh` from ``add_units_argument``."""
    return {"units": getattr(args, "units", "auto"), "strict": getattr(args, "strict_mesh", False)}


def cloud_options(args: argparse.Namespace) -> dict[str, Any]:
    """The keyword arguments of :func:`paintnet.io.mesh.load_point_cloud`."""
    return {"units": getattr(args, "units", "auto")}
