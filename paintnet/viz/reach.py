"""A PNG of a program coloured by reach-check status (``paintnet reach``), robot bases marked.

matplotlib is optional (the ``viz`` extra) and imported here, lazily; callers catch ImportError.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from paintnet.io.atomic import atomic_write_bytes
from paintnet.program import Program
from paintnet.viz.html import decimate_for_display

STATUS_COLOURS: dict[str, str] = {
    "ok": "#2ca02c",
    "unreachable": "#d62728",
    "joint_limit": "#ff7f0e",
    "collision": "#9467bd",
    "wrist_flip": "#e377c2",
    "speed_limit": "#bcbd22",
    "singular": "#17becf",
}
VIEWS = (("iso", 30.0, -60.0), ("front", 0.0, -90.0), ("top", 90.0, -90.0))


def render_reach_png(
    path: str | Path,
    program: Program,
    status: Sequence[str] | np.ndarray,
    vertices: np.ndarray | None = None,
    faces: np.ndarray | None = None,
    bases_mm: np.ndarray | Sequence[np.ndarray] | None = None,
    title: str = "",
    max_faces: int = 4000,
) -> Path:
    """Deposit points coloured by status (legend with counts) on the part, from three views."""
    import matplotlib  # optional dependency, imported lazily

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    labels = np.asarray(status)
    pts = [program.poses[:, :3]]
    tri = None
    if vertices is not None and faces is not None and len(faces):
        v, f, _ = decimate_for_display(vertices, faces, max_faces, [None])
        tri = v[f]
        pts.append(v)
    if bases_mm is not None and len(bases_mm):
        pts.append(np.asarray(bases_mm, float).reshape(-1, 3))
    allp = np.concatenate(pts)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    rng = np.maximum(hi - lo, 0.05 * max(float((hi - lo).max()), 1e-6))
    mid = (lo + hi) / 2
    fig = plt.figure(figsize=(12.6, 4.8))
    try:
        for c, (name, el, az) in enumerate(VIEWS):
            ax = fig.add_subplot(1, len(VIEWS), c + 1, projection="3d")
            ax.computed_zorder = False
            if tri is not None:
                ax.add_collection3d(
                    Poly3DCollection(tri, facecolors="#c8cad0", edgecolors="none", alpha=0.35)
                )
            for s, colour in STATUS_COLOURS.items():
                m = labels == s
                if m.any():
                    label = f"{s} ({int(m.sum())})" if c == 0 else None
                    p = program.poses[m, :3]
                    ax.scatter(*p.T, s=2 if s == "ok" else 5, c=colour, label=label, zorder=3)
            if bases_mm is not None and len(bases_mm):
                b = np.asarray(bases_mm, float).reshape(-1, 3)
                ax.scatter(*b.T, s=60, c="k", marker="^", label="robot base" if c == 0 else None)
            ax.set_xlim(mid[0] - rng[0] / 2, mid[0] + rng[0] / 2)
            ax.set_ylim(mid[1] - rng[1] / 2, mid[1] + rng[1] / 2)
            ax.set_zlim(mid[2] - rng[2] / 2, mid[2] + rng[2] / 2)
            ax.set_box_aspect(tuple(rng), zoom=0.9)
            ax.view_init(elev=el, azim=az)
            ax.set_axis_off()
            ax.set_title(name, fontsize=10)
        fig.legend(loc="lower center", ncol=8, fontsize=9, markerscale=3)
        if title:
            fig.suptitle(title, fontsize=11)
        fig.subplots_adjust(left=0, right=1, bottom=0.08, top=0.9, wspace=0)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=100)
    finally:
        plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return Path(path)
