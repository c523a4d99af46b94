"""Surface-true strokes: the learned sketch's strokes put back on the part.

The network's poses float: deposit points hover off or sink into the part, directions wander,
strokes jitter. Each stroke is densified (poses inserted where they are more than
``spacing_mm`` apart; its own poses kept, never thinned) and smoothed over
``smooth_sigma_poses``, then every pose is put back on the part:

* deposit point: the first hit of the ray from the nozzle along the predicted direction, if it
  lands within ``max_snap_mm`` of the predicted point on a face turned towards the gun; else the
  nearest paintable evaluation vertex within ``max_snap_mm``; else, if the deposit point is on
  the part already (within ``ON_PART_MM``), the pose as it is; else the pose is dropped;
* direction: the sketch's own, up to ``keep_tilt_deg`` (85°) from the local inward normal (an
  expert tilts the gun on reveals and edges); beyond that it is pulled to that angle;
* nozzle: the segment from the deposit point back to the nozzle (``standoff_mm``) must be clear
  of the part, and (with a :class:`~paintnet.plan.clearance.PoseCheck`) the nozzle itself clear
  of every surface; if not, the direction is pulled in only as far as clearance needs (to
  ``max_tilt_deg``, half of it, the inward normal), then (clearance) the normal tilted away
  from the near surface; if none is clear, the pose is dropped.

Strokes are then cut only where poses were dropped (the stroke leaves the part or cannot be
made clear) and where consecutive deposit points jump, and pieces shorter than
``min_length_mm`` are dropped: an expert's serpentine stays one stroke. ``split_corners`` also
cuts at corners (surface normal turning by more than ``corner_deg`` between poses) and
reversals (the path turning by more than ``reversal_deg``: jitter). Stroke order and running
direction are the sketch's.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from paintnet.config_keys import JsonConfig
from paintnet.errors import InputError
from paintnet.geometry.poses import unit_rows
from paintnet.plan.clearance import PoseCheck
from paintnet.program import Program


@dataclass(frozen=True)
class RefineConfig(JsonConfig):
    """Parameters of :func:`refine_program` (mm, degrees at this boundary)."""

    CONFIG_NAME = "refine config"

    spacing_mm: float = 20.0
    smooth_sigma_poses: float = 1.5
    max_snap_mm: float = 120.0
    max_tilt_deg: float = 30.0
    corner_deg: float = 60.0
    reversal_deg: float = 100.0
    jump_factor: float = 3.0
    min_length_mm: float = 50.0
    keep_tilt_deg: float = 85.0
    """A sketch pose's own direction is kept up to this angle from the inward normal (any
    direction that still sprays at the surface) and pulled in only as far as clearance needs (to
    ``max_tilt_deg``, then the normal): an expert tilts the gun on reveals and edges (45° on a
    window's frame) and leans out of shelf cells (up to 57° from the normal the ray meets there:
    with a 60° limit 15 414 of a held-out shelf expert's 167 395 poses were turned and 306 of
    them no longer cleared the part). Beyond it the direction is taken to this angle first."""
    split_corners: bool = False
    """Also cut strokes at corners and reversals (off: a stroke is cut only where it leaves
    the part, jumps or cannot be made clear, so an expert's serpentine stays one stroke)."""

    def __post_init__(self) -> None:
        for name in ("spacing_mm", "max_snap_mm", "min_length_mm", "jump_factor"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise InputError(f"refine config: {name} must be positive, got {v!r}")
        for name in ("max_tilt_deg", "corner_deg", "reversal_deg", "keep_tilt_deg"):
            if not 0 < getattr(self, name) <= 180:
                raise InputError(f"refine config: {name} must be in (0, 180]")


def limit_tilt(d: np.ndarray, inward: np.ndarray, max_tilt_rad: float) -> np.ndarray:
    """Rotate each unit ``d`` towards unit ``inward`` until their angle is ≤ ``max_tilt_rad``."""
    d, inward = unit_rows(d), unit_rows(inward)
    cos = np.clip(np.einsum("ij,ij->i", d, inward), -1.0, 1.0)
    ang = np.arccos(cos)
    out = d.copy()
    over = ang > max_tilt_rad
    if over.any():
        # the plane of d and inward; an antiparallel d has none: use inward itself
        perp = d[over] - cos[over, None] * inward[over]
        pn = np.linalg.norm(perp, axis=1, keepdims=True)
        ok = pn[:, 0] > 1e-9
        rot = np.where(
            ok[:, None],
            math.cos(max_tilt_rad) * inward[over]
            + math.sin(max_tilt_rad) * perp / np.where(pn > 1e-9, pn, 1.0),
            inward[over],
        )
        out[over] = rot
    return unit_rows(out)


def nozzle_clear(occluder, points: np.ndarray, d: np.ndarray, standoff_mm: float) -> np.ndarray:
    """``(n,)`` bool: the segment from 1 mm off each deposit point back to its nozzle is clear."""
    if len(points) == 0:
        return np.zeros(0, dtype=bool)
    back = -unit_rows(d)
    origins = points + 1.0 * back
    lengths = np.full(len(points), standoff_mm - 1.0)
    return ~np.asarray(occluder.blocked(origins, back, lengths), dtype=bool)


@dataclass(frozen=True)
class Snap:
    """Deposit points on the part, outward normals there, and which poses survived."""

    points: np.ndarray
    normals: np.ndarray
    ok: np.ndarray
    by_ray: np.ndarray


def snap_to_surface(
    mesh,  # trimesh.Trimesh
    surface,  # paintnet.sim.Surface
    paintable_tree,  # scipy cKDTree over paintable evaluation vertices
    paintable_idx: np.ndarray,
    poses: np.ndarray,
    standoff_mm: float,
    max_snap_mm: float,
) -> Snap:
    """Deposit points and outward normals on the part for ``(n, 6)`` poses (module docstring)."""
    n = len(poses)
    p, d = poses[:, :3], unit_rows(poses[:, 3:])
    out_p = np.zeros((n, 3))
    out_n = np.zeros((n, 3))
    ok = np.zeros(n, dtype=bool)
    by_ray = np.zeros(n, dtype=bool)
    if n == 0:
        return Snap(out_p, out_n, ok, by_ray)
    origins = p - standoff_mm * d
    loc, ray, tri = mesh.ray.intersects_location(origins, d, multiple_hits=False)
    if len(ray):
        fn = np.asarray(mesh.face_normals)[tri]
        good = (np.linalg.norm(loc - p[ray], axis=1) <= max_snap_mm) & (
            np.einsum("ij,ij->i", fn, d[ray]) < 0
        )
        r = ray[good]
        out_p[r], out_n[r], ok[r], by_ray[r] = loc[good], fn[good], True, True
    rest = np.flatnonzero(~ok)
    if len(rest) and len(paintable_idx):
        dist, j = paintable_tree.query(p[rest], distance_upper_bound=max_snap_mm)
        hit = np.isfinite(dist)
        r, v = rest[hit], paintable_idx[j[hit]]
        out_p[r], out_n[r], ok[r] = surface.vertices[v], surface.normals[v], True
    return Snap(out_p, out_n, ok, by_ray)


ON_PART_MM = 1.0
"""A deposit point this close to the part is on it."""


def _keep_on_part(mesh, snap: Snap, poses: np.ndarray) -> Snap:
    """Poses the snap lost whose deposit point is already on the part (an expert aiming past a
    panel's edge, or at a spot where no gun fits square to the surface) are kept where they
    are: a pose on the part has not left it."""
    lost = np.flatnonzero(~snap.ok)
    if len(lost) == 0:
        return snap
    import trimesh

    _, dist, tri = trimesh.proximity.closest_point(mesh, poses[lost, :3])
    on = dist <= ON_PART_MM
    r = lost[on]
    points, normals, ok = snap.points.copy(), snap.normals.copy(), snap.ok.copy()
    points[r] = poses[r, :3]
    normals[r] = np.asarray(mesh.face_normals)[tri[on]]
    ok[r] = True
    return Snap(points, normals, ok, snap.by_ray)


def split_runs(keep: np.ndarray, breaks: np.ndarray) -> list[slice]:
    """Maximal runs of ``keep`` poses, also cut before every index where ``breaks`` is True."""
    runs, start = [], None
    for i, k in enumerate(keep.tolist()):
        if k and start is not None and breaks[i]:
            runs.append(slice(start, i))
            start = i
        elif k and start is None:
            start = i
        elif not k and start is not None:
            runs.append(slice(start, i))
            start = None
    if start is not None:
        runs.append(slice(start, len(keep)))
    return runs


def densify(stroke: np.ndarray, spacing_mm: float) -> np.ndarray:
    """The stroke with poses inserted (linearly) into every interval longer than
    ``spacing_mm``; its own poses all kept, so a dense sketch (an expert's program) comes back
    pose for pose."""
    if len(stroke) < 2:
        return stroke.copy()
    step = np.linalg.norm(np.diff(stroke[:, :3], axis=0), axis=1)
    extra = np.maximum(np.ceil(step / spacing_mm - 1e-9).astype(np.int64), 1)
    if (extra == 1).all():
        return stroke.copy()
    parts = [stroke[:1]]
    for i, k in enumerate(extra.tolist()):
        t = (np.arange(1, k + 1) / k)[:, None]
        parts.append(stroke[i] + t * (stroke[i + 1] - stroke[i]))
    out = np.concatenate(parts)
    out[:, 3:] = unit_rows(out[:, 3:])
    return out


def _smooth(stroke: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian smoothing along the stroke (σ in poses), padded by point reflection about
    each end so that a straight, evenly spaced stretch comes back unchanged up to its ends
    (edge replication would pull the end poses together)."""
    from scipy.ndimage import gaussian_filter1d

    if sigma <= 0 or len(stroke) < 3:
        return stroke
    k = min(int(math.ceil(4.0 * sigma)), len(stroke) - 1)
    head = 2.0 * stroke[0] - stroke[k:0:-1]
    tail = 2.0 * stroke[-1] - stroke[-2 : -k - 2 : -1]
    padded = np.concatenate([head, stroke, tail])
    out = gaussian_filter1d(padded, sigma, axis=0, mode="nearest")[k : k + len(stroke)]
    out[[0, -1], :3] = stroke[[0, -1], :3]
    out[:, 3:] = unit_rows(out[:, 3:])
    return out


def _turn_breaks(pts: np.ndarray, normals: np.ndarray, cfg: RefineConfig) -> np.ndarray:
    """``(n,)`` bool: cut the stroke before pose i (jump, corner or reversal at i)."""
    n = len(pts)
    br = np.zeros(n, dtype=bool)
    if n < 2:
        return br
    step = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    br[1:] |= step > cfg.jump_factor * cfg.spacing_mm
    if not cfg.split_corners:
        return br
    cos_n = np.einsum("ij,ij->i", normals[1:], normals[:-1])
    br[1:] |= cos_n < math.cos(math.radians(cfg.corner_deg))
    if n >= 3:
        t = unit_rows(np.diff(pts, axis=0))
        cos_t = np.einsum("ij,ij->i", t[1:], t[:-1])
        moving = (step[1:] > 1e-6) & (step[:-1] > 1e-6)
        br[1:-1] |= moving & (cos_t < math.cos(math.radians(cfg.reversal_deg)))
    return br


def refine_program(
    sketch: Program,
    mesh,  # trimesh.Trimesh
    surface,  # paintnet.sim.Surface
    paintable: np.ndarray,
    standoff_mm: float,
    cfg: RefineConfig | None = None,
    forbidden: Callable[[np.ndarray], np.ndarray] | None = None,
    check: PoseCheck | None = None,
) -> tuple[Program, dict, np.ndarray]:
    """Surface-true strokes from a joined sketch (module docstring): the program, counts, and
    ``(P,)`` bool per pose of the program: its direction is the learned one (within the tilt
    cone and clear as predicted), not pulled to the cone's edge or replaced by a fallback.

    ``forbidden(points) -> bool`` marks deposit points no pass may aim at (keep-out zones).
    ``check``: the nozzle's clearance from the part as well (:mod:`paintnet.plan.clearance`);
    None: only the standoff segment is checked.
    Stroke ids record which sketch stroke each piece came from.
    """
    from scipy.spatial import cKDTree

    cfg = cfg or RefineConfig()
    idx = np.flatnonzero(paintable)
    tree = cKDTree(surface.vertices[idx]) if len(idx) else None
    max_tilt = math.radians(cfg.max_tilt_deg)
    keep_tilt = math.radians(max(cfg.keep_tilt_deg, cfg.max_tilt_deg))
    pieces: list[np.ndarray] = []
    learned_parts: list[np.ndarray] = []
    ids: list[int] = []
    stats = {"poses_in": 0, "by_ray": 0, "by_nearest": 0, "dropped": 0, "tilt_limited": 0}
    for sid, stroke in zip(sketch.stroke_ids.tolist(), sketch.strokes(), strict=True):
        s = _smooth(densify(stroke, cfg.spacing_mm), cfg.smooth_sigma_poses)
        stats["poses_in"] += len(s)
        snap = _keep_on_part(
            mesh, snap_to_surface(mesh, surface, tree, idx, s, standoff_mm, cfg.max_snap_mm), s
        )
        inward = np.where(snap.ok[:, None], -snap.normals, s[:, 3:])
        d = limit_tilt(s[:, 3:], inward, keep_tilt)
        in_cone = np.einsum("ij,ij->i", unit_rows(s[:, 3:]), inward) >= math.cos(keep_tilt)
        stats["tilt_limited"] += int((snap.ok & ~in_cone).sum())
        d_learned = d.copy()
        # blocked: pulled in only as far as clearance needs (the cone's edge, halfway, the
        # inward normal), then (clearance) the normal tilted away from the near surface
        steps = [a for a in (max_tilt, 0.5 * max_tilt) if a < keep_tilt]
        fallbacks = [limit_tilt(d, inward, a) for a in steps] + [inward]
        if check is None:
            clear = snap.ok & nozzle_clear(surface.occluder, snap.points, d, standoff_mm)
            for alt in fallbacks:
                retry = snap.ok & ~clear
                if not retry.any():
                    break
                d[retry] = alt[retry]
                clear[retry] = nozzle_clear(
                    surface.occluder, snap.points[retry], d[retry], standoff_mm
                )
        else:  # the nozzle clear of the part too
            on = np.flatnonzero(snap.ok)
            clear = np.zeros(len(s), dtype=bool)
            d[on], clear[on] = check.first_clear(
                snap.points[on], d[on], [f[on] for f in fallbacks], inward[on]
            )
        keep = clear
        learned = in_cone & np.all(d == d_learned, axis=1)  # no fallback direction
        if forbidden is not None and keep.any():
            keep = keep & ~forbidden(snap.points)
        stats["by_ray"] += int((keep & snap.by_ray).sum())
        stats["by_nearest"] += int((keep & ~snap.by_ray).sum())
        stats["dropped"] += int((~keep).sum())
        breaks = _turn_breaks(snap.points, snap.normals, cfg)
        for run in split_runs(keep, breaks):
            piece = np.concatenate([snap.points[run], d[run]], axis=1)
            if len(piece) < 2:
                continue
            piece[:, 3:] = _smooth(piece, 1.0)[:, 3:]
            length = float(np.linalg.norm(np.diff(piece[:, :3], axis=0), axis=1).sum())
            if length >= cfg.min_length_mm:
                pieces.append(piece)
                learned_parts.append(learned[run])
                ids.append(int(sid))
    stats["strokes_in"] = sketch.num_strokes
    stats["strokes_out"] = len(pieces)
    learned_all = np.concatenate(learned_parts) if learned_parts else np.zeros(0, dtype=bool)
    stats["learned_direction_poses"] = int(learned_all.sum())
    return Program.from_strokes(pieces, ids), stats, learned_all
