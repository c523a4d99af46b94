"""Added passes over a region of the evaluation surface: a raster laid on the region itself.

The plane-slicer baseline (:mod:`paintnet.planners.slicing`) keeps only surface visible from
*infinity* along a side's axis, so the inner walls of a bin, the cells of a shelf and the reveals
of a window — paintable, since a gun fits at standoff — are never painted. Completion needs
passes exactly there, so this module slices the region's own vertices instead of the mesh:

1. the faces touching the region are grouped by facing (nearest of 26 directions of the part's
   principal frame: faces, edges, corners of a cube, ≤ 27° from any normal), then into
   connected patches of the surface; a patch's vertices carry the normal of its own faces, so
   a vertex on a sharp edge is in the patch of each face meeting there;
2. each patch gets a travel direction (the hint, e.g. the learned strokes' dominant direction
   there, else the patch's longest extent) and is cut into bands ``spacing_mm`` apart across it,
   centred like the raster's planes (``offset`` shifts them by a share of the spacing);
3. along each band, one deposit point per ``step_mm`` cell: the cell's vertex nearest the band's
   centre line, so every point lies on the part; the spray direction is the smoothed inward
   patch normal, or the hint's ``aim`` there (the learned strokes' tilt, within the refine
   stage's cone); gaps longer than ``join_gap_mm`` split the pass;
4. passes run on ``extend_mm`` past their ends (full film at the patch's borders); a pose whose
   nozzle segment (standoff) is blocked — or, with a :class:`~paintnet.plan.clearance.PoseCheck`,
   whose nozzle comes too near any surface (a pass run on past the end of a shelf cell grazes
   the next panel) — sprays along the inward normal, then the patch's normal, then (clearance)
   the normal tilted away from the near surface, and is dropped if none is clear, splitting the
   pass.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable

import numpy as np
from scipy import sparse
from scipy.ndimage import gaussian_filter1d
from scipy.sparse.csgraph import connected_components

from paintnet.geometry.poses import unit_rows
from paintnet.plan.clearance import PoseCheck
from paintnet.plan.refine import nozzle_clear, split_runs
from paintnet.planners.slicing import plane_offsets
from paintnet.sim.surface import face_normals_angles

CREASE_DEG = 30.0
"""Faces whose normals are more than this apart meet at a sharp edge (:func:`patches`): the
refine stage's tilt cone, so a gun along the edge's blended normal would be outside it."""

TravelHint = Callable[[np.ndarray, np.ndarray], np.ndarray | None]
"""``hint(patch_points (n, 3), patch_normal (3,)) -> unit travel direction or None``. A hint may
also have ``aim(points (n, 3), inward (n, 3)) -> (n, 3)`` spray directions (the learned tilt;
:class:`paintnet.plan.pipeline.SketchHint`); without it passes spray along the inward normal."""


def facing_directions(axes: np.ndarray) -> np.ndarray:
    """The 26 unit directions (cube faces, edges, corners) in the frame of ``axes`` (rows)."""
    dirs = [np.array(c, float) for c in itertools.product((-1, 0, 1), repeat=3) if any(c)]
    local = unit_rows(np.array(dirs))
    return local @ np.asarray(axes)


def patches(
    surface, mask: np.ndarray, axes: np.ndarray, convex_edges: bool = False
) -> list[tuple[np.ndarray, np.ndarray]]:
    """``(vertex indices, their unit normals in the patch)`` of the masked surface's patches.

    *Faces* touching the mask are grouped by facing (nearest of the 26 directions) and edge
    connectivity; a patch holds its faces' masked vertices, each with the angle-weighted mean
    normal of the patch's faces around it (as the simulator's vertex normals, over the patch).
    A vertex on a sharp edge thus belongs to the patch of each face that meets there and is
    sprayed along that face's normal. Grouped by their own normals instead, the vertices of a
    convex 90° edge (normal blended 45° between the faces) formed a one-vertex-wide patch whose
    pass sprayed both faces 45° off their normals — outside the tilt cone, unlike any expert
    (half of window 0009's plan→expert PCD, docs/PLANNING.md). A *concave* sharp edge (an
    inside corner: a shelf cell's floor and back panel) keeps that patch as well: its 45° pass
    is the one whose nozzle stands clear of both faces (every face's own pass near the corner
    has its nozzle beside the other face, tilted away by the clearance), so without it shelf
    0010's film CV went from 0.144 to 0.328 (no sketch).

    ``convex_edges``: instead, only the patches of the *convex* sharp edges' vertices, along
    their blended normals — the passes that paint both faces' rims at once, which completion
    offers at a price (:attr:`paintnet.plan.complete.CompleteConfig.convex_edge_weight`).
    """
    f = surface.faces
    n_v = surface.num_vertices
    sel = np.flatnonzero(mask[f].any(axis=1))
    if len(sel) == 0:
        return []
    fs = f[sel]
    fn, angles = face_normals_angles(surface.vertices, fs)
    bins = np.argmax(fn @ facing_directions(axes).T, axis=1)
    # faces sharing an edge (consecutive in the sorted edge list)
    e = np.sort(np.concatenate([fs[:, [0, 1]], fs[:, [1, 2]], fs[:, [2, 0]]]), axis=1)
    owner = np.tile(np.arange(len(sel)), 3)
    key = e[:, 0].astype(np.int64) * n_v + e[:, 1]
    order = np.argsort(key, kind="stable")
    same = key[order[1:]] == key[order[:-1]]
    a, b = owner[order[:-1]][same], owner[order[1:]][same]
    # concave sharp edges: the faces' normals > CREASE_DEG apart, b's centre above a's plane
    centre = surface.vertices[fs].mean(axis=1)
    sharp = np.einsum("ij,ij->i", fn[a], fn[b]) < math.cos(math.radians(CREASE_DEG))
    concave = sharp & (np.einsum("ij,ij->i", centre[b] - centre[a], fn[a]) > 1e-6)
    inside = np.zeros(n_v, dtype=bool)
    inside[e[order[:-1]][same][concave].ravel()] = True
    if convex_edges:
        outside = np.zeros(n_v, dtype=bool)
        outside[e[order[:-1]][same][sharp & ~concave].ravel()] = True
        return [(p, surface.normals[p]) for p in vertex_patches(surface, mask & outside, axes)]
    keep = bins[a] == bins[b]
    a, b = a[keep], b[keep]
    g = sparse.coo_matrix((np.ones(len(a)), (a, b)), shape=(len(sel), len(sel)))
    _, comp = connected_components(g, directed=False)
    # (patch, vertex) pairs with the angle-weighted normals of the patch's faces there
    pv = comp.repeat(3).astype(np.int64) * n_v + fs.ravel()
    uniq, inv = np.unique(pv, return_inverse=True)
    w = fn.repeat(3, axis=0) * angles.ravel()[:, None]
    nrm = np.stack([np.bincount(inv, weights=w[:, i], minlength=len(uniq)) for i in range(3)], 1)
    pid, vid = uniq // n_v, uniq % n_v
    ok = mask[vid]
    pid, vid, nrm = pid[ok], vid[ok], unit_rows(nrm[ok])
    bounds = np.flatnonzero(np.diff(pid)) + 1
    out = list(zip(np.split(vid, bounds), np.split(nrm, bounds), strict=True))
    return out + [(p, surface.normals[p]) for p in vertex_patches(surface, mask & inside, axes)]


def vertex_patches(surface, mask: np.ndarray, axes: np.ndarray) -> list[np.ndarray]:
    """Vertex index sets of the masked vertices, grouped by the facing of their own (blended)
    normals and by connectivity: the patches of the concave edges in :func:`patches`."""
    idx = np.flatnonzero(mask)
    if len(idx) == 0:
        return []
    bins = np.argmax(surface.normals[idx] @ facing_directions(axes).T, axis=1)
    label = np.full(surface.num_vertices, -1)
    label[idx] = bins
    f = surface.faces
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    same = (label[e[:, 0]] >= 0) & (label[e[:, 0]] == label[e[:, 1]])
    e = e[same]
    n = surface.num_vertices
    g = sparse.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n))
    _, comp = connected_components(g, directed=False)
    comp_of = comp[idx]
    order = np.argsort(comp_of, kind="stable")
    bounds = np.flatnonzero(np.diff(comp_of[order])) + 1
    return [idx[order[s]] for s in np.split(np.arange(len(idx)), bounds)]


def _patch_frame(
    points: np.ndarray, normals: np.ndarray, areas: np.ndarray, hint: TravelHint | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(normal, travel, cut)`` unit vectors of one patch."""
    nbar = unit_rows((normals * areas[:, None]).sum(axis=0))
    t = hint(points, nbar) if hint is not None else None
    if t is None:
        c = points - points.mean(axis=0)
        c = c - np.outer(c @ nbar, nbar)
        w, v = np.linalg.eigh(c.T @ (c * areas[:, None]) + 1e-9 * np.eye(3))
        t = v[:, -1]
    t = t - (t @ nbar) * nbar
    if np.linalg.norm(t) < 1e-6:  # hint along the normal: any perpendicular
        t = np.cross(nbar, np.eye(3)[np.argmin(np.abs(nbar))])
    t = unit_rows(t)
    return nbar, t, np.cross(nbar, t)


def _extend(points: np.ndarray, dirs: np.ndarray, dist_mm: float, step_mm: float):
    n = max(1, math.ceil(dist_mm / step_mm))
    f = (np.arange(n, 0, -1) / n * dist_mm)[:, None]
    if len(points) >= 2:
        t0 = unit_rows(points[0] - points[min(3, len(points) - 1)])
        t1 = unit_rows(points[-1] - points[max(len(points) - 4, 0)])
    else:
        return points, dirs
    head, tail = points[0] + f * t0, points[-1] + f[::-1] * t1
    return (
        np.concatenate([head, points, tail]),
        np.concatenate([np.repeat(dirs[:1], n, 0), dirs, np.repeat(dirs[-1:], n, 0)]),
    )


def band_passes(
    surface,
    patch: np.ndarray,
    spacing_mm: float,
    step_mm: float,
    standoff_mm: float,
    hint: TravelHint | None = None,
    offset: float = 0.0,
    join_gap_mm: float = 40.0,
    extend_mm: float = 0.0,
    check: PoseCheck | None = None,
    normals: np.ndarray | None = None,
) -> list[np.ndarray]:
    """The passes (``(n, 6)`` poses) of one patch (module docstring).

    ``check``: poses keep the nozzle clear of the part too (:mod:`paintnet.plan.clearance`);
    None: only the standoff segment is checked. ``normals``: the patch's unit normals at its
    vertices (:func:`patches`); None: the surface's vertex normals.
    """
    pts = surface.vertices[patch]
    nrm = surface.normals[patch] if normals is None else np.asarray(normals)
    areas = surface.vertex_areas[patch]
    nbar, travel, cut = _patch_frame(pts, nrm, areas, hint)
    aim: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = getattr(hint, "aim", None)
    w, u = pts @ cut, pts @ travel
    offsets = plane_offsets(w, spacing_mm) + offset * spacing_mm
    out: list[np.ndarray] = []
    for off in offsets:
        band = np.flatnonzero(np.abs(w - off) <= 0.5 * spacing_mm)
        if len(band) == 0:
            continue
        cell = np.floor((u[band] - u[band].min()) / step_mm).astype(np.int64)
        # per cell: the vertex nearest the band's centre line
        order = np.lexsort((np.abs(w[band] - off), cell))
        first = np.concatenate([[True], np.diff(cell[order]) > 0])
        pick = band[order[first]]
        cells = cell[order[first]]
        p, n = pts[pick], nrm[pick]
        gaps = np.concatenate([[False], np.diff(cells) * step_mm > join_gap_mm])
        for run in split_runs(np.ones(len(p), dtype=bool), gaps):
            q, m = p[run], n[run]
            if len(q) == 1:  # a one-cell patch: a short pass across it
                q = np.stack([q[0] - 0.5 * step_mm * travel, q[0] + 0.5 * step_mm * travel])
                m = np.repeat(m, 2, axis=0)
            d = -unit_rows(gaussian_filter1d(m, 2.0, axis=0, mode="nearest"))
            if extend_mm > 0:
                q, d = _extend(q, d, extend_mm, step_mm)
            normal_d = d
            if aim is not None:  # the learned tilt where the sketch sprays here
                d = unit_rows(gaussian_filter1d(aim(q, d), 2.0, axis=0, mode="nearest"))
            if check is not None:  # blocked: the inward normal, the patch normal, tilted away
                fallbacks = (normal_d, np.broadcast_to(-nbar, d.shape))
                d, ok = check.first_clear(q, d, fallbacks, normal_d)
            else:
                ok = nozzle_clear(surface.occluder, q, d, standoff_mm)
                for fallback in (normal_d, np.broadcast_to(-nbar, d.shape)):
                    retry = ~ok
                    if not retry.any():
                        break
                    d = d.copy()  # blocked: the inward normal there, then the patch normal
                    d[retry] = fallback[retry]
                    ok[retry] = nozzle_clear(surface.occluder, q[retry], d[retry], standoff_mm)
            for r in split_runs(ok, np.zeros(len(q), dtype=bool)):
                if r.stop - r.start >= 2:
                    out.append(np.concatenate([q[r], d[r]], axis=1))
    return out


def region_passes(
    surface,
    mask: np.ndarray,
    axes: np.ndarray,
    spacing_mm: float,
    step_mm: float,
    standoff_mm: float,
    hint: TravelHint | None = None,
    offset: float = 0.0,
    extend_mm: float = 0.0,
    min_vertices: int = 3,
    check: PoseCheck | None = None,
    convex_edges: bool = False,
) -> list[np.ndarray]:
    """Passes over every patch of ``mask`` (a ``(V,)`` bool over evaluation vertices);
    ``convex_edges``: only along the convex sharp edges (:func:`patches`)."""
    out: list[np.ndarray] = []
    for patch, normals in patches(surface, mask, axes, convex_edges):
        if len(patch) >= min_vertices:
            out += band_passes(
                surface, patch, spacing_mm, step_mm, standoff_mm, hint, offset,
                extend_mm=extend_mm, check=check, normals=normals,
            )  # fmt: skip
    return out
