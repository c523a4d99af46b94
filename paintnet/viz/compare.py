"""Before/after pictures of concatenation (the paper's intra-stroke figure): segments vs strokes.

``before`` is usually the single-segment program predict writes (every segment its own colour),
``after`` the joined strokes; both go side by side, as PNG rows or HTML panels sharing one camera.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from paintnet.io.atomic import atomic_write_text
from paintnet.program import Program
from paintnet.viz.html import Scene, format_html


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
) -> Path:
    """Self-contained HTML with both programs side by side, orbiting together."""
    a, b = _captions(before, after, labels)
    scenes = [Scene(a, before), Scene(b, after, thickness)]
    atomic_write_text(path, format_html(scenes, vertices, faces, title))
    return Path(path)
