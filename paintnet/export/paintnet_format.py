"""The PaintNet ``trajectory.txt`` format (mm, degrees, ``yzx`` Euler, strokeId) as an exporter."""

from __future__ import annotations

from pathlib import Path

from paintnet.io.trajectory import write_trajectory
from paintnet.program import Program


def write_paintnet(program: Program, path: str | Path) -> list[Path]:
    """Write ``path`` with :func:`paintnet.io.trajectory.write_trajectory`."""
    write_trajectory(path, program)
    return [Path(path)]
