"""Classical baseline: a plane-slicer raster planner (noether's ``PlaneSlicer`` re-done on trimesh).

What users pick today instead of a learned planner ([noether] in docs/REFERENCES.md). Per gun side
(± each principal axis of the area-weighted surface, so closed parts are painted all round, unlike
noether's single mesh normal, noether #95): parallel cutting planes ``spacing`` apart, the visible
surface facing the gun on each plane as a pass, pieces closer than ``join_gap_mm`` joined, pieces
shorter than ``min_length_mm`` dropped, every other pass reversed (noether's
``SnakeOrganization``) and, optionally, passes linked at their ends into one gun-on stroke. The
strokes are finally sampled at constant gun speed every ``dt_s`` (PaintNet's 4 ms), so the output
is a :class:`~paintnet.program.Program` directly comparable with expert programs.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from paintnet.config_keys import JsonConfig
from paintnet.conventions import (
    FOOTPRINT_RADIUS_MM,
    GUN_SPEED_MM_S,
    PASS_SPACING_MM,
    SAMPLE_DT_S,
    STANDOFF_MM,
)
from paintnet.errors import InputError
from paintnet.planners.slicing import (
    SIDE_SETS,
    Piece,
    Side,
    make_sides,
    principal_axes,
    slice_side,
    visible_from,
)
from paintnet.program import Program

if TYPE_CHECKING:
    import trimesh

log = logging.getLogger(__name__)

ORIENTATIONS = ("approach", "normal")
FACE_SIDES = ("auto", "two-sided", "as-wound")


@dataclass(frozen=True)
class RasterConfig(JsonConfig):
    """Parameters of the raster planner (mm, s, degrees at this boundary); saved as plain JSON.

    ``spacing_mm=None`` derives the pass spacing from the footprint and the overlap:
    ``2 * footprint_radius_mm * (1 - overlap)`` (100 mm with the shared defaults, which is
    ``PASS_SPACING_MM``). ``orientation`` ``"approach"`` sprays along the side's approach axis,
    ``"normal"`` along the inward surface normal. ``extend_mm`` runs every pass on past its ends
    (a painter's overshoot; 0 as in noether's plane slicer), so part edges get full film; the
    run-out deposit points are off the surface. ``face_sides``: ``"as-wound"`` trusts
    the face normals; ``"two-sided"`` ignores winding (normals flipped towards the gun; the hidden
    inner side of a closed part fails the visibility test), so open sheets and badly wound meshes
    are painted too; ``"auto"`` uses the outward normals of closed, consistently wound meshes
    (turned outwards if the mesh is inside out) and two-sided faces otherwise.
    """

    CONFIG_NAME = "raster config"

    spacing_mm: float | None = None
    overlap: float = 1.0 - PASS_SPACING_MM / (2.0 * FOOTPRINT_RADIUS_MM)
    footprint_radius_mm: float = FOOTPRINT_RADIUS_MM
    standoff_mm: float = STANDOFF_MM
    min_length_mm: float = 50.0
    join_gap_mm: float = 50.0
    extend_mm: float = 0.0
    link_passes: bool = True
    link_max_mm: float | None = None
    speed_mm_s: float = GUN_SPEED_MM_S
    dt_s: float = SAMPLE_DT_S
    max_tilt_deg: float = 60.0
    sides: str = "pca6"
    orientation: str = "approach"
    face_sides: str = "auto"

    def __post_init__(self) -> None:
        positive = ["footprint_radius_mm", "standoff_mm", "speed_mm_s", "dt_s"]
        if self.spacing_mm is not None:
            positive.append("spacing_mm")
        if self.link_max_mm is not None:
            positive.append("link_max_mm")
        for name in positive:
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InputError(f"raster config: {name} must be a positive number, got {v!r}")
        for name in ("min_length_mm", "join_gap_mm", "extend_mm"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise InputError(f"raster config: {name} must be >= 0, got {v!r}")
        if not 0.0 <= self.overlap < 1.0:
            raise InputError(f"raster config: overlap must be in [0, 1), got {self.overlap!r}")
        if not 0.0 < self.max_tilt_deg < 90.0:
            raise InputError(
                f"raster config: max_tilt_deg must be in (0, 90), got {self.max_tilt_deg!r}"
            )
        if self.sides not in SIDE_SETS:
            raise InputError(f"raster config: sides must be one of {SIDE_SETS}, got {self.sides!r}")
        if self.face_sides not in FACE_SIDES:
            raise InputError(
                f"raster config: face_sides must be one of {FACE_SIDES}, got {self.face_sides!r}"
            )
        if self.orientation not in ORIENTATIONS:
            raise InputError(
                f"raster config: orientation must be one of {ORIENTATIONS}, got {self.orientation!r}"
            )

    @property
    def pass_spacing_mm(self) -> float:
        if self.spacing_mm is not None:
            return float(self.spacing_mm)
        return 2.0 * self.footprint_radius_mm * (1.0 - self.overlap)

    @property
    def step_mm(self) -> float:
        """Distance between consecutive poses: gun speed times the sampling period."""
        return self.speed_mm_s * self.dt_s

    @property
    def link_limit_mm(self) -> float:
        return 1.5 * self.pass_spacing_mm if self.link_max_mm is None else float(self.link_max_mm)


@dataclass(frozen=True)
class RasterPlan:
    """A planned program plus what the planner did per side (for ``plan.json``)."""

    program: Program
    axes: np.ndarray
    """``(3, 3)`` principal axes (rows) used for the sides."""
    sides: list[dict]
    """Per side: name, axis, passes (non-empty), strokes."""
    faces: str = "outward"
    """How faces were treated: ``outward``, ``outward (mesh was inside out)`` or ``two-sided``."""


def _bridge(a: Piece, b: Piece, step_mm: float) -> Piece:
    """``a`` then a straight run to ``b`` then ``b`` (normals interpolated across the bridge)."""
    p0, p1 = a.points[-1], b.points[0]
    n = max(1, math.ceil(float(np.linalg.norm(p1 - p0)) / step_mm))
    f = (np.arange(1, n) / n)[:, None]
    mid_n = a.normals[-1] + f * (b.normals[0] - a.normals[-1])
    mid_n /= np.maximum(np.linalg.norm(mid_n, axis=1, keepdims=True), 1e-12)
    return Piece(
        np.concatenate([a.points, p0 + f * (p1 - p0), b.points]),
        np.concatenate([a.normals, mid_n, b.normals]),
        np.concatenate([a.on_surface, np.zeros(len(f), dtype=bool), b.on_surface]),
    )


def _end_tangent(points: np.ndarray, reach_mm: float) -> np.ndarray:
    """Unit direction out of the polyline's first point, averaged over ``reach_mm`` of arc."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    k = min(int(np.searchsorted(s, min(reach_mm, 0.5 * s[-1]))), len(points) - 1)
    t = points[0] - points[max(k, 1)]
    return t / max(float(np.linalg.norm(t)), 1e-12)


def _extend(p: Piece, dist_mm: float, step_mm: float) -> Piece:
    """Run-out of ``dist_mm`` straight past both ends of a piece (points off the surface)."""
    n = max(1, math.ceil(dist_mm / step_mm))
    f = (np.arange(n, 0, -1) / n * dist_mm)[:, None]
    head = p.points[0] + f * _end_tangent(p.points, 10.0 * step_mm)
    tail = p.points[-1] + f[::-1] * _end_tangent(p.points[::-1], 10.0 * step_mm)
    off = np.zeros(n, dtype=bool)
    return Piece(
        np.concatenate([head, p.points, tail]),
        np.concatenate(
            [np.repeat(p.normals[:1], n, 0), p.normals, np.repeat(p.normals[-1:], n, 0)]
        ),
        np.concatenate([off, p.on_surface, off]),
    )


def _join_pass(pieces: list[Piece], cfg: RasterConfig) -> list[Piece]:
    """Join neighbouring pieces of one pass across gaps up to ``join_gap_mm``; drop short ones;
    add the run-out."""
    out: list[Piece] = []
    for p in pieces:
        if out and np.linalg.norm(p.points[0] - out[-1].points[-1]) <= cfg.join_gap_mm:
            out[-1] = _bridge(out[-1], p, cfg.step_mm)
        else:
            out.append(p)
    out = [p for p in out if p.length_mm >= cfg.min_length_mm]
    if cfg.extend_mm > 0:
        out = [_extend(p, cfg.extend_mm, cfg.step_mm) for p in out]
    return out


def _side_strokes(passes: list[list[Piece]], cfg: RasterConfig) -> tuple[list[Piece], int]:
    """Snake-order the passes of one side and link pass ends into strokes."""
    kept = [q for q in (_join_pass(p, cfg) for p in passes) if q]
    ordered: list[tuple[int, Piece]] = []
    for j, pieces in enumerate(kept):
        if j % 2:
            pieces = [p.reversed() for p in reversed(pieces)]
        ordered.extend((j, p) for p in pieces)
    strokes: list[Piece] = []
    last_pass = -1
    for j, p in ordered:
        if (
            strokes
            and cfg.link_passes
            and j == last_pass + 1
            and np.linalg.norm(p.points[0] - strokes[-1].points[-1]) <= cfg.link_limit_mm
        ):
            strokes[-1] = _bridge(strokes[-1], p, cfg.step_mm)
        else:
            strokes.append(p)
        last_pass = j
    return strokes, len(kept)


def resample_polyline(
    points: np.ndarray, directions: np.ndarray, step_mm: float
) -> tuple[np.ndarray, np.ndarray]:
    """Sample a polyline every ``step_mm`` of arc length from its start (constant gun speed).

    Directions are interpolated linearly and renormalised. The tail shorter than one step is
    dropped: the gun moves on for less than one sampling period there.
    """
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    keep = np.concatenate([[True], seg > 0])
    s, points, directions = s[keep], points[keep], directions[keep]
    q = np.arange(0.0, s[-1] + 1e-9 * max(s[-1], 1.0), step_mm)
    p = np.stack([np.interp(q, s, points[:, k]) for k in range(3)], axis=1)
    d = np.stack([np.interp(q, s, directions[:, k]) for k in range(3)], axis=1)
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
    return p, d


def gun_clear(
    mesh: trimesh.Trimesh, piece: Piece, d: np.ndarray, standoff_mm: float, eps_mm: float
) -> np.ndarray:
    """``(n,)`` bool: the gun behind each point (nozzle at ``p - standoff * d`` and beyond) is clear.

    On the surface, the ray from the point back along ``-d`` must miss the part (so the spray
    reaches it and the nozzle is outside). Bridge and link points may lie inside a convex part
    (a chord under a curved surface), so there the ray starts at the nozzle: it must miss the
    part too, which also rules out a nozzle inside a closed part.
    """
    start = np.where(piece.on_surface[:, None], piece.points, piece.points - standoff_mm * d)
    return visible_from(mesh, start, -d, eps_mm)


def _clear_runs(
    mesh: trimesh.Trimesh,
    p: Piece,
    d: np.ndarray,
    cfg: RasterConfig,
    eps_mm: float,
) -> list[slice]:
    """Index runs of a stroke whose gun is clear of the part and that are long enough."""
    ok = gun_clear(mesh, p, d, cfg.standoff_mm, eps_mm)
    min_len = cfg.min_length_mm
    runs, start = [], None
    for i, good in enumerate([*ok.tolist(), False]):
        if good and start is None:
            start = i
        elif not good and start is not None:
            sub = p.points[start:i]
            if len(sub) >= 2 and np.linalg.norm(np.diff(sub, axis=0), axis=1).sum() >= min_len:
                runs.append(slice(start, i))
            start = None
    return runs


def face_orientation(mesh: trimesh.Trimesh, face_sides: str) -> tuple[float, bool]:
    """``(normal_sign, two_sided)`` for :func:`~paintnet.planners.slicing.slice_side`."""
    if face_sides == "as-wound":
        return 1.0, False
    if face_sides == "two-sided":
        return 1.0, True
    if mesh.is_watertight and mesh.is_winding_consistent:
        return (-1.0 if float(mesh.volume) < 0 else 1.0), False
    return 1.0, True


def plan_raster_detailed(mesh: trimesh.Trimesh, cfg: RasterConfig | None = None) -> RasterPlan:
    """:func:`plan_raster` plus the per-side bookkeeping written to ``plan.json``."""
    cfg = RasterConfig() if cfg is None else cfg
    if len(mesh.faces) == 0 or float(mesh.area) <= 0:
        raise InputError("cannot plan a raster on an empty mesh")
    _, axes, _ = principal_axes(mesh)
    scale = float(np.linalg.norm(np.ptp(np.asarray(mesh.vertices), axis=0)))
    eps = 1e-4 * scale
    fine = min(cfg.step_mm, 0.01 * scale)
    sign, two_sided = face_orientation(mesh, cfg.face_sides)
    strokes: list[np.ndarray] = []
    report: list[dict] = []
    for side in make_sides(axes, cfg.sides):
        passes = slice_side(
            mesh,
            side,
            cfg.pass_spacing_mm,
            math.radians(cfg.max_tilt_deg),
            fine,
            eps,
            sign,
            two_sided,
        )
        pieces, n_pass = _side_strokes(passes, cfg)
        n_before = len(strokes)
        for piece in pieces:
            d = _directions(piece, side, cfg)
            for run in _clear_runs(mesh, piece, d, cfg, eps):
                p, dd = resample_polyline(piece.points[run], d[run], cfg.step_mm)
                if len(p) >= 2:
                    strokes.append(np.concatenate([p, dd], axis=1))
        report.append(
            {
                "name": side.name,
                "axis": side.axis.tolist(),
                "travel": side.travel.tolist(),
                "passes": n_pass,
                "strokes": len(strokes) - n_before,
            }
        )
        log.debug("side %s: %d passes, %d strokes", side.name, n_pass, len(strokes) - n_before)
    faces = (
        "two-sided" if two_sided else ("outward" if sign > 0 else "outward (mesh was inside out)")
    )
    return RasterPlan(Program.from_strokes(strokes), axes, report, faces)


def _directions(piece: Piece, side: Side, cfg: RasterConfig) -> np.ndarray:
    if cfg.orientation == "normal":
        return -piece.normals
    return np.broadcast_to(-side.axis, piece.points.shape).copy()


def plan_raster(mesh: trimesh.Trimesh, cfg: RasterConfig | None = None) -> Program:
    """Plan a raster program for ``mesh`` (mm): strokes of poses (deposit point, unit direction).

    Deterministic. Deposit points lie on the surface except across joined gaps, pass links and
    run-outs (``extend_mm``); the nozzle (``standoff_mm`` behind each point) and the ray behind
    it are clear of the part.
    """
    return plan_raster_detailed(mesh, cfg).program


def plan_summary(plan: RasterPlan, cfg: RasterConfig) -> dict:
    """JSON-ready summary: parameters, stroke count, path length, duration, sides."""
    prog = plan.program
    lengths = prog.stroke_path_lengths_mm()
    return {
        "planner": "plane-slicer raster",
        "config": cfg.to_dict(),
        "pass_spacing_mm": cfg.pass_spacing_mm,
        "pose_spacing_mm": cfg.step_mm,
        "num_strokes": prog.num_strokes,
        "num_poses": prog.num_poses,
        "path_length_mm": float(lengths.sum()),
        "duration_s": float(prog.num_poses * cfg.dt_s),
        "principal_axes": plan.axes.tolist(),
        "faces": plan.faces,
        "sides": plan.sides,
    }
