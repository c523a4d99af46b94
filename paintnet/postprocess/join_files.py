"""File-level joining: ``trajectory.txt`` of single-segment strokes -> joined ``trajectory.txt``.

What ``paintnet join`` does, as a library call. The normalisation in which τ is measured comes
from the part: its vertex mean is the centre and its scale is ``scale_mm`` when given (use the
dataset's per-dataset factor the model was trained with), otherwise the part's own max vertex
distance from that mean (the per-mesh scale). τ only depends on the scale — link costs are
differences of poses — so with ``scale_mm`` alone the centre is left at 0.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from paintnet.conventions import WEIGHT_ORIENT
from paintnet.errors import InputError
from paintnet.geometry.normalize import Normalization, max_vertex_distance_mm
from paintnet.io.atomic import atomic_write_text, ensure_outside
from paintnet.io.trajectory import read_trajectory, write_trajectory
from paintnet.postprocess.concatenate import DEFAULT_TAU, join_program
from paintnet.postprocess.modifiers import Modifier
from paintnet.program import Program, Timing, carry_timing

log = logging.getLogger(__name__)


def join_normalization(
    vertices_mm: np.ndarray | None = None,
    scale_mm: float | None = None,
    weight_orient: float = WEIGHT_ORIENT,
) -> Normalization:
    """The space τ is measured in: part centre, ``scale_mm`` or else the part's own scale."""
    if vertices_mm is None and scale_mm is None:
        raise ValueError("joining needs the part's mesh or an explicit scale in mm")
    center: tuple[float, ...] = (0.0, 0.0, 0.0)
    if vertices_mm is not None:
        v = np.asarray(vertices_mm, dtype=float)
        center = tuple(float(x) for x in v.mean(axis=0))
        if scale_mm is None:
            scale_mm = max_vertex_distance_mm(v)
    return Normalization(center, float(scale_mm), weight_orient)  # type: ignore[arg-type]


def join_trajectory_file(
    segments_path: str | Path,
    out_dir: str | Path,
    mesh_path: str | Path | None = None,
    scale_mm: float | None = None,
    tau: float = DEFAULT_TAU,
    overlap: int = 1,
    weight_orient: float = WEIGHT_ORIENT,
    modifiers: Modifier | None = None,
    mesh_options: dict | None = None,
    timing: Timing | None = None,
    protected: Sequence[str | Path] = (),
) -> tuple[Program, Path]:
    """Join ``segments_path`` (one stroke per segment) into ``out_dir/trajectory.txt``.

    ``mesh_options`` are passed to :func:`paintnet.io.mesh.load_mesh` (``units``, ``strict``).
    Also writes ``out_dir/join.json`` (τ, normalisation, counts, and ``timing``: the segments'
    timing — default constant speed — carried through the joining, which keeps every pose's
    share of time, and through the modifiers, :func:`paintnet.program.carry_timing`, with the
    joined program's spray and cycle time). Returns the joined program and the trajectory path.
    """
    protected = [segments_path, *protected] + ([mesh_path] if mesh_path else [])
    ensure_outside(out_dir, protected, writes=("trajectory.txt", "join.json"))
    vertices = None
    if mesh_path is not None:
        from paintnet.io.mesh import load_mesh

        vertices = np.asarray(load_mesh(mesh_path, **(mesh_options or {})).vertices)
    if scale_mm is not None and not (np.isfinite(scale_mm) and scale_mm > 0):
        raise InputError(f"--scale-mm must be a positive number, got {scale_mm}")
    norm = join_normalization(vertices, scale_mm, weight_orient)
    segments = read_trajectory(segments_path)
    joined = join_program(segments, norm, tau, overlap, source=segments_path)
    log.info(
        "%s: %d segments -> %d strokes (tau=%g, scale %.1f mm)",
        segments_path, segments.num_strokes, joined.num_strokes, tau, norm.scale_mm,
    )  # fmt: skip
    timing = timing or Timing.constant_speed()
    if modifiers is not None:
        unmodified = joined
        joined = modifiers(joined)
        timing = carry_timing(unmodified, joined, timing)
    out = Path(out_dir) / "trajectory.txt"
    write_trajectory(out, joined)
    info = {
        "segments": str(segments_path),
        "mesh": None if mesh_path is None else str(mesh_path),
        "tau": tau,
        "overlap": overlap,
        "normalization": norm.to_dict(),
        "num_segments": segments.num_strokes,
        "num_strokes": joined.num_strokes,
        "num_poses": joined.num_poses,
        "timing": timing.to_dict(),
        "spray_time_s": timing.spray_time_s(joined),
        "cycle_time_s": timing.cycle_time_s(joined),
    }
    atomic_write_text(Path(out_dir) / "join.json", json.dumps(info, indent=2) + "\n")
    return joined, out
