"""Before/after pictures of concatenation (the paper's intra-stroke figure): segments vs strokes.

``before`` is usually the single-segment program predict writes (every segment its own colour),
``after`` the joined strokes: as PNG rows side by side, or as two layers of one interactive view
(:mod:`paintnet.viz.view3d`) to switch between.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from paintnet.program import Program


def _captions(before: Program, after: Program, labels: Sequence[str]) -> tuple[str, str]:
    return (
        f"{labels[0]}: {before.num_strokes} strokes",
        f"{labels[1]}: {after.num_strokes} strokes",
    )


def compare_png(
    path: str | Path,
    before: Program,
    after: Program,
    vertices: np.ndarray | None = None,
    faces: np.ndarray | None = None,
    thickness: np.ndarray | None = None,
    labels: Sequence[str] = ("before", "after"),
    views: Sequence[tuple[str, float, float]] = (("iso", 30.0, -60.0), ("top", 90.0, -90.0)),
    title: str | None = None,
) -> Path:
    """PNG with one row per program and one column per view."""
    from paintnet.viz.png import render_panels

    a, b = _captions(before, after, labels)
    return render_panels(
        path, [(a, before, None), (b, after, thickness)], vertices, faces, views, title
    )


def compare_html(
    path: str | Path,
    before: Program,
    after: Program,
    vertices: np.ndarray | None = None,
    faces: np.ndarray | None = None,
    thickness: np.ndarray | None = None,
    labels: Sequence[str] = ("before", "after"),
    title: str = "paintnet: before / after concatenation",
    robot: dict[str, Any] | None = None,
) -> Path:
    """Self-contained interactive view with both programs as layers (``after`` shown first);
    ``robot``: the arm block of ``after``'s reach check (:func:`paintnet.robot.view.arm_block`)."""
    from paintnet.viz.view3d import Layer, write_view

    a, b = _captions(before, after, labels)
    layers = [Layer(b, after, film_um=thickness), Layer(a, before, visible=False)]
    arm = None if robot is None else dict(robot, layer=b)
    return write_view(path, layers, vertices=vertices, faces=faces, title=title, robot=arm)
