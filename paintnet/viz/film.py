"""Film thickness in colour: the palette of ``coverage.ply`` and the four-view film picture.

Grey is unpainted; green (thin) → yellow (thick) up to the 99th percentile of the painted film,
so one hot spot does not wash the picture out. :func:`render_film_png` draws the part from four
views as a shaded mesh coloured by face film (matplotlib's Agg backend, imported lazily: the
``viz`` extra); ``max_faces`` reduces big meshes by vertex clustering (each display vertex the
area-weighted mean film of its cluster), since matplotlib is slow: the surface stays whole.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from paintnet.io.atomic import atomic_open

GREEN = np.array([0.0, 0.5, 0.0])
YELLOW = np.array([1.0, 0.92, 0.0])
GREY = np.array([0.62, 0.62, 0.62])
FIGURE_FACES = 12_000
"""Faces a film picture draws at most when its caller asks for a subset (demo, plan report)."""
VIEWS = ((30, -60), (30, 120), (90, -90), (-30, 30))
"""(elevation°, azimuth°) of the four panels."""


def film_scale_um(film_um: np.ndarray) -> float:
    """Colour scale top: the 99th percentile of the painted film (robust to hot spots)."""
    painted = film_um[film_um > 1e-8]
    return float(np.percentile(painted, 99)) if len(painted) else 1.0


def film_colors(film_um: np.ndarray, vmax_um: float) -> np.ndarray:
    """RGB in [0, 1]: grey where unpainted, green → yellow as film goes 0 → ``vmax_um``."""
    s = np.clip(np.asarray(film_um) / max(vmax_um, 1e-12), 0.0, 1.0)[:, None]
    rgb = GREEN + s * (YELLOW - GREEN)
    return np.where((np.asarray(film_um) > 1e-8)[:, None], rgb, GREY)


def render_film_png(
    path: Path,
    vertices: np.ndarray,
    faces: np.ndarray,
    film_um: np.ndarray,
    title: str,
    max_faces: int | None = None,
) -> None:
    """Four views of the part, shaded, coloured by face film (mean of its vertices' film)."""
    from paintnet.sim.surface import vertex_areas_mm2
    from paintnet.viz.html import display_clusters
    from paintnet.viz.png import pyplot

    plt = pyplot()
    from matplotlib.colors import LinearSegmentedColormap, Normalize
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    vmax = film_scale_um(film_um)
    if max_faces is not None and len(faces) > max_faces:
        c = display_clusters(vertices, faces, max_faces)
        film_um = c.mean(film_um, vertex_areas_mm2(vertices, faces))
        vertices, faces = c.vertices, c.faces
    colors = film_colors(film_um[faces].mean(axis=1), vmax)
    tris = vertices[faces]
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    fig = plt.figure(figsize=(12, 9), dpi=90)
    normals = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    unit = normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    closed = _is_closed(faces)
    for k, (elev, azim) in enumerate(VIEWS):
        ax = fig.add_subplot(2, 2, k + 1, projection="3d")
        # matplotlib sorts polygons only roughly; on a closed surface drop the faces turned away
        e, a = np.radians(elev), np.radians(azim)
        eye = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
        keep = normals @ eye > 0 if closed else np.ones(len(tris), dtype=bool)
        # Lambert shading with the light at the viewer: faces turned away darken
        shaded = colors * (0.45 + 0.55 * np.abs(unit @ eye))[:, None]
        ax.add_collection3d(
            # edges in the face colour hide the anti-aliasing seams between small triangles
            Poly3DCollection(
                tris[keep], facecolors=shaded[keep], edgecolors=shaded[keep], linewidths=0.3
            )
        )
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_box_aspect(np.maximum(hi - lo, 1e-6 * max(float((hi - lo).max()), 1.0)))
        ax.view_init(elev=elev, azim=azim)
        ax.set_title(f"elev {elev}°, azim {azim}°", fontsize=9)
        ax.set_axis_off()
    cmap = LinearSegmentedColormap.from_list("film", [GREEN, YELLOW])
    sm = plt.cm.ScalarMappable(norm=Normalize(0, vmax), cmap=cmap)
    fig.colorbar(sm, ax=fig.axes, shrink=0.6, label="film thickness (µm); grey: unpainted")
    fig.suptitle(title, fontsize=11)
    with atomic_open(path, "wb") as f:
        fig.savefig(f, format="png")
    plt.close(fig)


def _is_closed(faces: np.ndarray) -> bool:
    """Every edge shared by exactly two faces, in opposite directions (consistently oriented)."""
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    fwd = {tuple(x) for x in e.tolist()}
    return len(fwd) == len(e) and all((b, a) in fwd for a, b in fwd)
