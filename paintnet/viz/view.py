"""File-level pictures: what ``paintnet view`` does, as a library call."""

from __future__ import annotations

from pathlib import Path
from typing import Any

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
    simulate: bool = False,
    timing_path: str | Path | None = None,
    robot: dict[str, Any] | None = None,
) -> Path:
    """Write a PNG or HTML (by ``out``'s suffix) of a trajectory on its part.

    With ``before_path`` (e.g. the single-segment prediction) the picture puts it beside the
    trajectory, before/after concatenation. ``mesh_options``: keyword arguments of
    :func:`paintnet.io.mesh.load_mesh` (``units``, ``strict``). ``simulate`` (HTML, with a
    mesh): the page lays the simulator's film along the program as its time slider plays
    (timing from the sidecar ``timing_path``, else constant speed); the part is then drawn at
    the simulator's evaluation resolution. ``robot`` (HTML): the robot arm block of the
    trajectory's reach check (:func:`paintnet.robot.view.reach_view_arm`), played with the
    program's time slider.
    """
    out = Path(out)
    if out.suffix.lower() not in SUFFIXES:
        raise InputError(f"output must end in {' or '.join(SUFFIXES)}", out)
    inputs = [
        p for p in (trajectory_path, mesh_path, thickness_path, before_path, timing_path) if p
    ]
    if simulate and (mesh_path is None or out.suffix.lower() != ".html"):
        raise InputError("--simulate needs --mesh and an .html output", out)
    if simulate and thickness_path is not None:
        raise InputError("give --simulate or --thickness, not both", thickness_path)
    if robot is not None and out.suffix.lower() != ".html":
        raise InputError("--reach draws the robot arm in the 3-D view: give --out FILE.html", out)
    ensure_outside(out, inputs)
    if out.suffix.lower() == ".png":
        from paintnet.optional import require

        require("matplotlib", "a PNG picture (--out FILE.html needs nothing extra)")
    program = read_trajectory(trajectory_path)
    vertices = faces = thickness = mesh = None
    if mesh_path is not None:
        from paintnet.io.mesh import load_mesh

        mesh = load_mesh(mesh_path, **(mesh_options or {}))
        vertices, faces = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    if thickness_path is not None:
        if vertices is None:
            raise InputError("--thickness needs --mesh", thickness_path)
        thickness = load_thickness(thickness_path, len(vertices))
    html = out.suffix.lower() == ".html"
    if simulate:
        return _simulated_view(out, program, mesh, before_path, timing_path, title, robot)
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
                robot=robot,
            )
        return compare_png(out, before, program, vertices, faces, thickness, title=title)
    if html:
        from paintnet.viz.html import write_html

        return write_html(out, program, vertices, faces, thickness, title=title, robot=robot)
    from paintnet.viz.png import render_png

    return render_png(out, program, vertices, faces, thickness, title=title)


def _simulated_view(
    out: Path,
    program,
    mesh,
    before_path: str | Path | None,
    timing_path: str | Path | None,
    title: str | None,
    robot: dict[str, Any] | None = None,
) -> Path:
    """The HTML view with the film laid along the program by the simulator."""
    from paintnet.program import read_timing
    from paintnet.sim import SprayParams, prepare_surface
    from paintnet.viz.view3d import Layer, write_view

    params = SprayParams()
    timing = read_timing(timing_path) if timing_path is not None else None
    surface = prepare_surface(mesh, params)
    layers = [Layer("program", program, timing, play=True)]
    if before_path is not None:
        layers.append(Layer("before", read_trajectory(before_path), visible=False))
    title = title or f"paintnet: {program.num_strokes} strokes, {program.num_poses} poses"
    arm = None if robot is None else dict(robot, layer="program")
    return write_view(out, layers, surface=surface, params=params, title=title, robot=arm)
