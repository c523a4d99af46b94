"""A picture of synthetic parts with their expert strokes (for the README)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from paintnet.conventions import CATEGORIES


def render_overview(
    out_png: str | Path, seed: int = 0, indices: tuple[int, ...] = (0, 1), dpi: int = 70
) -> None:
    """Grid of parts (rows: ``indices``; columns: categories), each stroke in its own colour."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from paintnet.synth.generate import generate_sample
    from paintnet.viz.png import pyplot

    plt = pyplot()

    fig = plt.figure(figsize=(3.2 * len(CATEGORIES), 3.0 * len(indices)))
    cmap = plt.get_cmap("tab10")
    for r, i in enumerate(indices):
        for c, cat in enumerate(CATEGORIES):
            mesh, program, name = generate_sample(cat, seed, i)
            ax = fig.add_subplot(
                len(indices), len(CATEGORIES), r * len(CATEGORIES) + c + 1, projection="3d"
            )
            tri = mesh.vertices[mesh.faces]
            shade = 0.55 + 0.35 * np.abs(mesh.face_normals @ np.array([0.3, -0.5, 0.8]))
            poly = Poly3DCollection(
                tri, facecolors=np.repeat(shade[:, None], 3, 1), edgecolors="none", alpha=0.3
            )
            ax.add_collection3d(poly)
            for k, s in enumerate(program.strokes()):
                p = s[:: max(1, len(s) // 400), :3]
                ax.plot(p[:, 0], p[:, 1], p[:, 2], color=cmap(k % 10), lw=1.0)
            lo, hi = mesh.bounds
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])
            ax.set_zlim(lo[2], hi[2])
            ax.set_box_aspect(hi - lo)
            ax.view_init(elev=22, azim=-62)
            ax.set_axis_off()
            ax.set_title(f"{cat}: {program.num_strokes} strokes", fontsize=9)
    fig.subplots_adjust(left=0, right=1, bottom=0, top=0.95, wspace=0, hspace=0.08)
    Path(out_png).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=dpi)
    plt.close(fig)
