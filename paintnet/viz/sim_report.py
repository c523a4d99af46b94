"""Writing a simulation to disk (``paintnet simulate``): report.json, thickness.npy, coverage.ply, coverage.png.

* ``report.json``: metrics (see :mod:`paintnet.sim.coverage`), the timing the program was run
  with (``timing`` = its rule, ``seconds_per_pose`` or ``gun_speed_mm_s``, ``spray_time_s``,
  ``cycle_time_s``; the reference's under ``metrics.reference``), the :class:`SprayParams` used,
  the surface resolution and the inputs; NaN is written as ``null``.
* ``thickness.npy``: film (µm, float64) per vertex of the mesh *as stored in its file*: the
  first ``num_original`` evaluation vertices, or on a clustered surface (a scan, fine CAD:
  ``surface.resolution``) the film of each vertex's cell; ``thickness_eval.npy`` holds every
  evaluation vertex (``reference_thickness*.npy`` likewise when a reference was simulated).
* ``coverage.ply``: the evaluation mesh (its first vertices are the file's unless clustered)
  with a float vertex property ``thickness_um`` and an RGB colour: grey = no paint, green
  (thin) → yellow (thick).
* ``coverage.png``: the part from four views in the same colours
  (:func:`paintnet.viz.film.render_film_png`; matplotlib, lazily).

Every file is written atomically.
"""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path
from typing import Any

import numpy as np

from paintnet.io.atomic import atomic_save_npy, atomic_write_bytes, atomic_write_text
from paintnet.viz.film import film_colors, film_scale_um, render_film_png

log = logging.getLogger(__name__)

REPORT_FACES = 30_000
"""``coverage.png`` draws a coarser subdivision of the part beyond this many faces."""
TIMING_KEYS = (
    "timing",
    "seconds_per_pose",
    "gun_speed_mm_s",
    "stroke_speeds_mm_s",
    "air_speed_mm_s",
    "spray_time_s",
    "cycle_time_s",
)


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
        "surface": s.describe(),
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
        atomic_save_npy(
            out / "reference_thickness.npy", s.at_mesh_vertices(result.reference_film_um)
        )
        atomic_save_npy(out / "reference_thickness_eval.npy", result.reference_film_um)
    vmax = film_scale_um(result.film_um)
    atomic_write_bytes(out / "coverage.ply", ply_bytes(s.vertices, s.faces, result.film_um, vmax))
    if png:
        v, f, t = _plot_mesh(s, result.film_um)
        pc = report.get("pc_percent")
        title = f"mean film {report['mean_film_um'] or 0:.1f} µm" + (
            f", PC {pc:.1f} %" if pc is not None else ""
        )
        render_film_png(out / "coverage.png", v, f, t, title)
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
    if len(faces) <= REPORT_FACES:
        return surface.vertices, faces, film_um
    if surface.cell_mm is not None:  # clustered: cluster its vertices again, coarser
        from paintnet.sim.surface import cluster_surface

        cell = surface.cell_mm * np.sqrt(len(faces) / REPORT_FACES)
        v, f, _, _, cid = cluster_surface(
            surface.vertices, faces, surface.normals, surface.vertex_areas, cell
        )
        return v, f, np.bincount(cid, weights=film_um) / np.bincount(cid)
    v0, f0 = surface.mesh_vertices, surface.original_faces
    factor = 2.0 ** np.ceil(np.log2(np.sqrt(len(faces) / REPORT_FACES)))
    while True:
        v, f = trimesh.remesh.subdivide_to_size(v0, f0, surface.max_edge_mm * factor, max_iter=40)
        if len(f) <= REPORT_FACES or len(f) <= len(f0):
            break
        factor *= 2
    _, nearest = cKDTree(surface.vertices).query(v)
    return v, f, film_um[nearest]
