"""File-level pictures: what ``paintnet view`` does, as a library call."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from paintnet.errors import InputError
from paintnet.io.atomic import ensure_outside
from paintnet.io.trajectory import read_trajectory

SUFFIXES = (".png", ".html")


def load_thickness(path: str | Path, num_vertices: int) -> np.ndarray:
    """Per-vertex film thickness (µm) from a ``.npy`` (as ``paintnet simulate`` writes it)."""
    try:
        t = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as e:
        raise InputError(f"cannot read thickness array ({type(e).__name__})", path) from None
    t = np.asarray(t, dtype=float).reshape(-1)
    if len(t) != num_vertices:
        raise InputError(
            f"{len(t)} thickness values but the mesh has {num_vertices} vertices", path
        )
    if not np.isfinite(t).all():
        raise InputError("thickness contains NaN or infinite values", path)
    return t


def render_view(
    out: str | Path,
    trajectory_path: str | Path,
    mesh_path: str | Path | None = None,
    thickness_path: str | Path | None = None,
    before_path: str | Path | None = None,
    title: str | None = None,
    mesh_options: dict | None = None,
) -> Path:
    """Write a PNG or HTML (by ``out``'s suffix) of a trajectory on its part.

    With ``before_path`` (e.g. the single-segment prediction) the picture puts it beside the
    trajectory, before/after concatenation. ``mesh_options``: keyword arguments of
    :func:`paintnet.io.mesh.load_mesh` (``units``, ``strict``).
    """
    out = Path(out)
    if out.suffix.lower() not in SUFFIXES:
        raise InputError(f"output must end in {' or '.join(SUFFIXES)}", out)
    inputs = [p for p in (trajectory_path, mesh_path, thickness_path, before_path) if p]
    ensure_outside(out, inputs)
    if out.suffix.lower() == ".png":
        from paintnet.optional import require

        require("matplotlib", "a PNG picture (--out FILE.html needs nothing extra)")
    program = read_trajectory(trajectory_path)
    vertices = faces = thickness = None
    if mesh_path is not None:
        from paintnet.io.mesh import load_mesh

        mesh = load_mesh(mesh_path, **(mesh_options or {}))
        vertices, faces = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    if thickness_path is not None:
        if vertices is None:
            raise InputError("--thickness needs --mesh", thickness_path)
        thickness = load_thickness(thickness_path, len(vertices))
    html = out.suffix.lower() == ".html"
    if before_path is not None:
        from paintnet.viz.compare import compare_html, compare_png

        before = read_trajectory(before_path)
        if html:
            return compare_html(
                out,
                before,
                program,
                vertices,
                faces,
                thickness,
                title=title or "paintnet: before / after concatenation",
            )
        return compare_png(out, before, program, vertices, faces, thickness, title=title)
    if html:
        from paintnet.viz.html import write_html

        return write_html(out, program, vertices, faces, thickness, title=title)
    from paintnet.viz.png import render_png

    return render_png(out, program, vertices, faces, thickness, title=title)
