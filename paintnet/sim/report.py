"""Writing a simulation to disk: report.json, thickness.npy, coverage.ply, coverage.png.

* ``report.json``: metrics (see :mod:`paintnet.sim.coverage`), the timing the program was run
  with (``timing`` = its rule, ``seconds_per_pose`` or ``gun_speed_mm_s``, ``spray_time_s``,
  ``cycle_time_s``; the reference's under ``metrics.reference``), the :class:`SprayParams` used,
  the surface resolution and the inputs; NaN is written as ``null``.
* ``thickness.npy``: film (µm, float64) per vertex of the mesh *as stored in its file*, i.e. the
  first ``num_original`` evaluation vertices; ``thickness_eval.npy`` holds every evaluation vertex
  (``reference_thickness*.npy`` likewise when a reference was simulated).
* ``coverage.ply``: the evaluation mesh (its first vertices are the file's) with a float vertex
  property ``thickness_um`` and an RGB colour: grey = no paint, green (thin) → yellow (thick).
* ``coverage.png``: the part from four views in the same colours (matplotlib, Agg, lazily).

Every file is written atomically.
"""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path
from typing import Any

import numpy as np

from paintnet.io.atomic import atomic_open, atomic_save_npy, atomic_write_bytes, atomic_write_text

log = logging.getLogger(__name__)

GREEN = np.array([0.0, 0.5, 0.0])
YELLOW = np.array([1.0, 0.92, 0.0])
GREY = np.array([0.62, 0.62, 0.62])
MAX_PLOT_FACES = 30_000
TIMING_KEYS = (
    "timing",
    "seconds_per_pose",
    "gun_speed_mm_s",
    "stroke_speeds_mm_s",
    "air_speed_mm_s",
    "spray_time_s",
    "cycle_time_s",
)


def film_scale_um(film_um: np.ndarray) -> float:
    """Colour scale top: the 99th percentile of the painted film (robust to hot spots)."""
    painted = film_um[film_um > 1e-8]
    return float(np.percentile(painted, 99)) if len(painted) else 1.0


def film_colors(film_um: np.ndarray, vmax_um: float) -> np.ndarray:
    """RGB in [0, 1]: grey where unpainted, green → yellow as film goes 0 → ``vmax_um``."""
    s = np.clip(np.asarray(film_um) / max(vmax_um, 1e-12), 0.0, 1.0)[:, None]
    rgb = GREEN + s * (YELLOW - GREEN)
    return np.where((np.asarray(film_um) > 1e-8)[:, None], rgb, GREY)


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return None if not math.isfinite(float(x)) else float(x)
    if isinstance(x, np.integer):
        return int(x)
    return x


def ply_bytes(
    vertices: np.ndarray, faces: np.ndarray, film_um: np.ndarray, vmax_um: float
) -> bytes:
    """Binary little-endian PLY with ``thickness_um`` and colour per vertex."""
    rgb = np.round(film_colors(film_um, vmax_um) * 255).astype(np.uint8)
    vdt = np.dtype(
        [
            ("x", "<f4"),
            ("y", "<f4"),
            ("z", "<f4"),
            ("thickness_um", "<f4"),
            ("red", "u1"),
            ("green", "u1"),
            ("blue", "u1"),
        ]
    )
    va = np.empty(len(vertices), dtype=vdt)
    va["x"], va["y"], va["z"] = vertices.T.astype(np.float32)
    va["thickness_um"] = film_um
    va["red"], va["green"], va["blue"] = rgb.T
    fdt = np.dtype([("n", "u1"), ("i", "<i4", (3,))])
    fa = np.empty(len(faces), dtype=fdt)
    fa["n"] = 3
    fa["i"] = faces
    header = (
        "ply\nformat binary_little_endian 1.0\ncomment paintnet simulate: film thickness in um\n"
        f"element vertex {len(vertices)}\nproperty float x\nproperty float y\nproperty float z\n"
        "property float thickness_um\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
        f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n"
    )
    return header.encode("ascii") + va.tobytes() + fa.tobytes()


def render_png(
    path: Path, vertices: np.ndarray, faces: np.ndarray, film_um: np.ndarray, title: str
) -> None:
    """Four views of the part coloured by face film (mean of its vertices)."""
    import matplotlib  # noqa: TID251 - optional, imported lazily

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: TID251
    from matplotlib.colors import LinearSegmentedColormap, Normalize  # noqa: TID251
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    vmax = film_scale_um(film_um)
    face_film = film_um[faces].mean(axis=1)
    colors = film_colors(face_film, vmax)
    tris = vertices[faces]
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    fig = plt.figure(figsize=(12, 9), dpi=90)
    views = [(30, -60), (30, 120), (90, -90), (-30, 30)]
    normals = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    closed = _is_closed(faces)
    for k, (elev, azim) in enumerate(views):
        ax = fig.add_subplot(2, 2, k + 1, projection="3d")
        # matplotlib sorts polygons only roughly; on a closed surface drop the faces turned away
        e, a = np.radians(elev), np.radians(azim)
        eye = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
        keep = normals @ eye > 0 if closed else np.ones(len(tris), dtype=bool)
        ax.add_collection3d(
            # edges in the face colour hide the anti-aliasing seams between small triangles
            Poly3DCollection(
                tris[keep], facecolors=colors[keep], edgecolors=colors[keep], linewidths=0.3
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


def write_report(
    out_dir: str | Path,
    result: Any,  # SimulationResult
    inputs: dict[str, str] | None = None,
    png: bool = True,
) -> dict[str, Any]:
    """Write every output of one simulated part into ``out_dir``; returns the report dict."""
    from paintnet.optional import available

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    png = png and available("matplotlib", "coverage.png")
    s = result.surface
    report = {
        "metrics": result.metrics,
        # the rule the film was simulated with and its one value (seconds_per_pose, ...)
        **{k: result.metrics[k] for k in TIMING_KEYS if k in result.metrics},
        **{
            k: result.metrics.get(k)
            for k in (
                "pc_percent",
                "pc_area_percent",
                "pc_face_percent",
                "mean_film_um",
                "film_cv",
                "overspray_percent",
                "area_above_target_percent",
                "paintable_area_percent",
                "paintable_above_target_percent",
            )
        },
        "params": result.params.to_dict(),
        "surface": {
            "mesh_vertices": s.num_original,
            "eval_vertices": s.num_vertices,
            "eval_faces": len(s.faces),
            "max_edge_mm": s.max_edge_mm,
            "area_mm2": s.area_mm2,
        },
        "timing_s": result.extra,
        "inputs": inputs or {},
        "files": {
            "thickness": "thickness.npy",
            "thickness_eval": "thickness_eval.npy",
            "ply": "coverage.ply",
            "png": "coverage.png" if png else None,
        },
    }
    report = _jsonable(report)
    atomic_save_npy(out / "thickness.npy", result.film_at_mesh_vertices())
    atomic_save_npy(out / "thickness_eval.npy", result.film_um)
    if result.reference_film_um is not None:
        atomic_save_npy(out / "reference_thickness.npy", result.reference_film_um[: s.num_original])
        atomic_save_npy(out / "reference_thickness_eval.npy", result.reference_film_um)
    vmax = film_scale_um(result.film_um)
    atomic_write_bytes(out / "coverage.ply", ply_bytes(s.vertices, s.faces, result.film_um, vmax))
    if png:
        v, f, t = _plot_mesh(s, result.film_um)
        pc = report.get("pc_percent")
        title = f"mean film {report['mean_film_um'] or 0:.1f} µm" + (
            f", PC {pc:.1f} %" if pc is not None else ""
        )
        render_png(out / "coverage.png", v, f, t, title)
    atomic_write_text(out / "report.json", json.dumps(report, indent=2) + "\n")
    return report


def _plot_mesh(surface: Any, film_um: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The mesh to draw: the evaluation mesh, or a coarser subdivision when it has too many faces.

    The coarser mesh subdivides the part with edges a power of two longer than the evaluation
    edge (so its vertices are evaluation vertices, up to rounding) and takes each vertex's film
    from the nearest evaluation vertex.
    """
    import trimesh
    from scipy.spatial import cKDTree

    faces = surface.faces
    if len(faces) <= MAX_PLOT_FACES:
        return surface.vertices, faces, film_um
    n0 = surface.num_original
    v0, f0 = surface.vertices[:n0], surface.original_faces
    factor = 2.0 ** np.ceil(np.log2(np.sqrt(len(faces) / MAX_PLOT_FACES)))
    while True:
        v, f = trimesh.remesh.subdivide_to_size(v0, f0, surface.max_edge_mm * factor, max_iter=40)
        if len(f) <= MAX_PLOT_FACES or len(f) <= len(f0):
            break
        factor *= 2
    _, nearest = cKDTree(surface.vertices).query(v)
    return v, f, film_um[nearest]
