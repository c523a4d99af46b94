"""A self-contained interactive HTML viewer: part, strokes, spray arrows, film thickness.

One file, no network: the renderer (``assets/viewer.js``, canvas 2-D, painter's algorithm,
orbit/pan/zoom) and the data (base64 float32 arrays in a JSON block) are inlined, so it opens
offline from disk in any browser. Large meshes are reduced for display by vertex clustering
(:func:`decimate_for_display`) so the page stays interactive. After drawing, the page sets
``document.title`` and ``body[data-status]`` to ``ok:<triangles drawn>`` (``error:<message>`` on
failure), which the headless-browser test reads.
"""

from __future__ import annotations

import base64
import html
import json
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from paintnet.conventions import STANDOFF_MM
from paintnet.io.atomic import atomic_write_text
from paintnet.program import Program

DEFAULT_MAX_FACES = 40000


@dataclass(frozen=True)
class Scene:
    """One panel: a program (mm) and optional per-vertex film thickness (µm)."""

    title: str
    program: Program
    thickness: np.ndarray | None = None


def _b64(a: np.ndarray, dtype: str) -> str:
    return base64.b64encode(np.ascontiguousarray(a, dtype=dtype).tobytes()).decode("ascii")


def decimate_for_display(
    vertices: np.ndarray,
    faces: np.ndarray,
    max_faces: int = DEFAULT_MAX_FACES,
    values: Sequence[np.ndarray | None] = (),
) -> tuple[np.ndarray, np.ndarray, list[np.ndarray | None]]:
    """Vertex-clustering reduction to at most ~``max_faces`` faces (for display only).

    Vertices are snapped to a grid (coarsened until few enough faces survive), each cell's
    vertices merge into their mean, and per-vertex ``values`` (e.g. thickness) are averaged the
    same way. Degenerate and duplicate faces are dropped. Meshes already small are returned as is.
    """
    v = np.asarray(vertices, dtype=float)
    f = np.asarray(faces, dtype=np.int64)
    vals = [None if x is None else np.asarray(x, dtype=float) for x in values]
    if len(f) <= max_faces:
        return v, f, vals
    extent = float(np.ptp(v, axis=0).max()) or 1.0
    cell = extent / np.sqrt(max_faces / 2.0)
    for _ in range(30):
        key = np.floor((v - v.min(axis=0)) / cell).astype(np.int64)
        _, cluster, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
        cluster = cluster.reshape(-1)
        nf = cluster[f]
        ok = (nf[:, 0] != nf[:, 1]) & (nf[:, 1] != nf[:, 2]) & (nf[:, 0] != nf[:, 2])
        nf = np.unique(nf[ok], axis=0)
        if len(nf) <= max_faces:
            break
        cell *= 1.25
    nv = len(counts)

    def mean(x: np.ndarray) -> np.ndarray:
        out = np.zeros((nv,) + x.shape[1:])
        np.add.at(out, cluster, x)
        return out / counts.reshape((-1,) + (1,) * (x.ndim - 1))

    return mean(v), nf, [None if x is None else mean(x) for x in vals]


def format_html(
    scenes: Sequence[Scene],
    vertices: np.ndarray | None = None,
    faces: np.ndarray | None = None,
    title: str = "paintnet",
    max_faces: int = DEFAULT_MAX_FACES,
    arrow_mm: float | None = None,
) -> str:
    """The page for one or more side-by-side ``scenes`` over a shared part mesh (optional)."""
    mesh = None
    thick = [s.thickness for s in scenes]
    if vertices is not None and faces is not None and len(faces):
        for t in thick:
            if t is not None and len(t) != len(vertices):
                raise ValueError(
                    f"thickness has {len(t)} values, the mesh {len(vertices)} vertices"
                )
        v, f, thick = decimate_for_display(vertices, faces, max_faces, thick)
        mesh = {"vertices": _b64(v, "<f4"), "faces": _b64(f, "<u4")}
    elif any(t is not None for t in thick):
        raise ValueError("film thickness needs the part's mesh")
    payload = {
        "title": title,
        "mesh": mesh,
        "arrow_mm": float(arrow_mm) if arrow_mm else float(STANDOFF_MM * 0.5),
        "scenes": [
            {
                "title": s.title,
                "strokes": [
                    {"id": int(i), "poses": _b64(st, "<f4")}
                    for i, st in zip(s.program.stroke_ids, s.program.strokes())
                ],
                "thickness": None if t is None else _b64(t, "<f4"),
                "thickness_max": None if t is None else float(max(np.max(t), 1e-12)),
                "thickness_unit": "µm",
            }
            for s, t in zip(scenes, thick)
        ],
    }
    data = json.dumps(payload).replace("</", "<\\/")
    js = resources.files("paintnet.viz").joinpath("assets/viewer.js").read_text(encoding="utf-8")
    if "</script" in js.lower():
        raise RuntimeError("viewer.js must not contain a closing script tag")
    return _PAGE.format(title=html.escape(title), data=data, js=js)


def write_html(
    path: str | Path,
    program: Program,
    vertices: np.ndarray | None = None,
    faces: np.ndarray | None = None,
    thickness: np.ndarray | None = None,
    title: str | None = None,
    max_faces: int = DEFAULT_MAX_FACES,
) -> Path:
    """Write the viewer of one program (optionally on its part, coloured by film thickness)."""
    title = title or f"paintnet: {program.num_strokes} strokes, {program.num_poses} poses"
    scene = Scene(title, program, thickness)
    atomic_write_text(path, format_html([scene], vertices, faces, title, max_faces))
    return Path(path)


_PAGE = """<!doctype html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
  body {{ margin: 0; overflow: hidden; font: 13px system-ui, sans-serif; background: #fff; color: #222; }}
  #bar {{ padding: 6px 10px; border-bottom: 1px solid #ddd; }}
  #bar label {{ margin-left: 12px; }}
  #panels {{ display: flex; gap: 8px; padding: 8px; }}
  .caption {{ padding: 2px 0 4px; color: #444; }}
  canvas {{ display: block; border: 1px solid #e2e2e6; cursor: grab; }}
</style>
</head>
<body data-status="loading">
<div id="bar"><b>{title}</b>
  <label><input type="checkbox" id="show-part" checked> part</label>
  <label><input type="checkbox" id="show-strokes" checked> strokes</label>
  <label><input type="checkbox" id="show-arrows" checked> spray arrows</label>
  <span style="margin-left:12px;color:#777">drag: orbit &middot; shift-drag: pan &middot;
  wheel: zoom &middot; r: reset</span></div>
<div id="panels"></div>
<script type="application/json" id="paintnet-data">{data}</script>
<script>
{js}
</script>
</body>
</html>
"""
