"""PNG pictures of a program on its part: strokes in distinct colours, poses as spray arrows.

Headless (matplotlib's Agg backend, imported lazily: install the ``viz`` extra). The part is
drawn flat-shaded (or coloured by film thickness), reduced for display like the HTML viewer;
each stroke gets its own colour (golden-ratio hues, distinct for hundreds of strokes) and a
subset of its poses an arrow from the nozzle side to the deposit point.
"""

from __future__ import annotations

import colorsys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from paintnet.conventions import STANDOFF_MM
from paintnet.io.atomic import atomic_write_bytes
from paintnet.program import Program
from paintnet.viz.html import decimate_for_display

DEFAULT_VIEWS: tuple[tuple[str, float, float], ...] = (
    ("iso", 30.0, -60.0),
    ("front", 0.0, -90.0),
    ("top", 90.0, -90.0),
)
"""(name, elevation°, azimuth°) of the panels."""


def stroke_colours(n: int) -> np.ndarray:
    """``(n, 3)`` RGB in [0, 1]: hues spaced by the golden ratio (as in the HTML viewer)."""
    return np.array([colorsys.hsv_to_rgb((k * 0.618033988749895) % 1, 0.85, 0.9) for k in range(n)])


def pyplot() -> Any:
    """matplotlib's pyplot on the headless Agg backend, imported on first use (``viz`` extra).

    paintnet imports matplotlib only inside :mod:`paintnet.viz` (ruff's TID251 ban elsewhere).
    """
    import matplotlib  # optional dependency, imported lazily

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def draw_program(
    ax,  # a matplotlib 3-D Axes
    program: Program,
    vertices: np.ndarray | None = None,
    faces: np.ndarray | None = None,
    thickness: np.ndarray | None = None,
    view: tuple[float, float] = (30.0, -60.0),
    max_faces: int = 6000,
    max_arrows: int = 150,
    arrow_mm: float = STANDOFF_MM * 0.5,
) -> None:
    """Draw the part, strokes and arrows into a 3-D axes, with equal axis scales."""
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    # Draw in zorder (part, then strokes, then arrows): the faded back side stands in for depth.
    ax.computed_zorder = False
    pts = [program.poses[:, :3]] if program.num_poses else []
    el, az = np.deg2rad(view)
    eye = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    if vertices is not None and faces is not None and len(faces):
        v, f, (th,) = decimate_for_display(vertices, faces, max_faces, [thickness])
        tri = v[f]
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
        shade = 0.4 + 0.6 * np.abs(n @ eye)
        if th is not None:
            import matplotlib

            base = matplotlib.colormaps["viridis"](th[f].mean(axis=1) / max(th.max(), 1e-12))[:, :3]
        else:
            base = np.tile([0.80, 0.81, 0.84], (len(f), 1))
        ax.add_collection3d(
            Poly3DCollection(
                tri, facecolors=base * shade[:, None], edgecolors="none", alpha=0.55, zorder=1
            )
        )
        pts.append(v)
    colours = stroke_colours(program.num_strokes)
    strokes = program.strokes()
    # mplot3d has no depth test: poses sprayed away from the viewer (gun behind the part as seen
    # from here) are faded so the visible side reads clearly.
    segs, seg_rgba = [], []
    for k, s in enumerate(strokes):
        if len(s) < 2:
            continue
        # d points from the gun to the surface: the gun is on our side when d points away from us.
        facing = ((s[:-1, 3:6] + s[1:, 3:6]) @ eye) < 0.0
        segs.append(np.stack([s[:-1, :3], s[1:, :3]], axis=1))
        rgba = np.tile([*colours[k], 1.0], (len(s) - 1, 1))
        rgba[~facing, 3] = 0.15
        seg_rgba.append(rgba)
    if segs:
        ax.add_collection3d(
            Line3DCollection(
                np.concatenate(segs), colors=np.concatenate(seg_rgba), linewidths=1.6, zorder=2
            )
        )
    if program.num_poses:
        step = max(1, int(np.ceil(program.num_poses / max_arrows)))
        idx = np.arange(0, program.num_poses, step)
        p = program.poses[idx]
        tails = p[:, :3] - arrow_mm * p[:, 3:6]
        rgba = np.column_stack([colours[program.stroke_index[idx]], np.ones(len(idx))])
        rgba[p[:, 3:6] @ eye >= 0.0, 3] = 0.15
        ax.add_collection3d(
            Line3DCollection(
                np.stack([tails, p[:, :3]], axis=1), colors=rgba, linewidths=0.7, zorder=3
            )
        )
        single = [s[0, :3] for s in strokes if len(s) == 1]
        if single:
            ax.scatter(*np.array(single).T, s=4, c="k", zorder=3)
    allp = np.concatenate(pts) if pts else np.zeros((1, 3))
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    # Equal scales on all axes: the box takes the data's proportions (flat sides kept visible).
    rng = np.maximum(hi - lo, 0.05 * max(float((hi - lo).max()), 1e-6))
    mid = (lo + hi) / 2
    ax.set_xlim(mid[0] - rng[0] / 2, mid[0] + rng[0] / 2)
    ax.set_ylim(mid[1] - rng[1] / 2, mid[1] + rng[1] / 2)
    ax.set_zlim(mid[2] - rng[2] / 2, mid[2] + rng[2] / 2)
    ax.set_box_aspect(tuple(rng), zoom=0.9)
    ax.view_init(elev=view[0], azim=view[1])
    ax.set_axis_off()


def render_panels(
    path: str | Path,
    panels: Sequence[tuple[str, Program, np.ndarray | None]],
    vertices: np.ndarray | None = None,
    faces: np.ndarray | None = None,
    views: Sequence[tuple[str, float, float]] = DEFAULT_VIEWS,
    title: str | None = None,
    dpi: int = 110,
) -> Path:
    """A grid PNG: one row per panel ``(caption, program, thickness)``, one column per view."""
    import io

    plt = pyplot()
    import textwrap

    rows, cols = len(panels), len(views)
    lines = textwrap.wrap(title, width=int(38 * cols)) if title else []
    head_in = 0.3 + 0.25 * len(lines)  # room for the title and the first row's captions
    height = 4.0 * rows + head_in
    fig = plt.figure(figsize=(4.2 * cols, height))
    try:
        for r, (caption, prog, th) in enumerate(panels):
            for c, (vname, el, az) in enumerate(views):
                ax = fig.add_subplot(rows, cols, r * cols + c + 1, projection="3d")
                draw_program(ax, prog, vertices, faces, th, (el, az))
                ax.set_title(f"{caption} ({vname})" if caption else vname, fontsize=10)
        if lines:
            fig.suptitle("\n".join(lines), fontsize=12, y=1 - 0.1 / height, va="top")
        top = 1 - head_in / height
        fig.subplots_adjust(left=0, right=1, bottom=0, top=top, wspace=0, hspace=0.08)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=dpi)
    finally:
        plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return Path(path)


def render_png(
    path: str | Path,
    program: Program,
    vertices: np.ndarray | None = None,
    faces: np.ndarray | None = None,
    thickness: np.ndarray | None = None,
    title: str | None = None,
    views: Sequence[tuple[str, float, float]] = DEFAULT_VIEWS,
    dpi: int = 110,
) -> Path:
    """The program on its part from a few ``views`` (default iso, front, top)."""
    title = title or f"{program.num_strokes} strokes, {program.num_poses} poses"
    return render_panels(path, [("", program, thickness)], vertices, faces, views, title, dpi)
