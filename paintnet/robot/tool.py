"""Can a real gun be there? The straight gun's tool line against the part, for experts and plans.

An expert pose is only a program if a gun can be at it: the nozzle ``STANDOFF_MM`` behind the
deposit point, the gun body (a cylinder, :class:`paintnet.robot.model.Gun`'s default 300 mm ×
40 mm) from the nozzle back to the flange, the arm's last link (the default robot's, 200 mm ×
60 mm) on to the wrist, and the forearm (1142.5 mm × 110 mm) held in line with them, as a
painter reaches into a cell or a bin with the wrist straight. That line follows from the pose
alone; the rest of the arm is the placement's business (:mod:`paintnet.robot`). Without the
forearm the gun fits, but the reach check finds the forearm on the rim of a narrow bin or the
front of a shelf cell (docs/REACH.md). The geometry is the robot module's own
(:func:`paintnet.robot.roll.tool_line`, :func:`paintnet.robot.collide.capsule_spheres`: the same
sphere chains :func:`paintnet.robot.roll.tool_line_hits` scores), read without Pinocchio, so
generating data never needs the ``robot`` extra.

The part side is exact rather than sampled: the mesh is subdivided to short edges (the same
surface) and :class:`paintnet.geometry.distance.SurfaceDistance` decides every sphere, so a pose
called clear here is clear for the reach check's sampled surface too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from paintnet.conventions import STANDOFF_MM
from paintnet.geometry.distance import SurfaceDistance
from paintnet.geometry.poses import unit_rows
from paintnet.robot.collide import capsule_spheres
from paintnet.robot.model import DEFAULT_ROBOT, Gun, builtin_table, dh_forearm, dh_last_link
from paintnet.robot.roll import tool_line

VOXEL_MM = 10.0
"""Voxel size of the distance field that settles most spheres before the fine grid is asked
(coarser on a part whose box would hold more than ``MAX_VOXELS``): a sphere's voxel lies at a
centre distance ``D`` from the nearest voxel holding a grid point, so every grid point is at
least ``D − cell·√3`` and one at most ``D + cell·√3`` from the sphere's centre; only spheres
whose bound falls between those ask the grid's KD tree (the same answer, tested)."""
MAX_VOXELS = 4_000_000
SUBDIVIDE_MM = 10.0
"""Edge length of the subdivisions both tests use: the fast test's slack is this / √3, and the
exact test is needed only for spheres within this band of the radius."""


@dataclass(frozen=True)
class StraightGun:
    """A straight gun at the expert's standoff, the last link behind its flange and the forearm
    continuing their line from the wrist (mm; a zero forearm leaves it out)."""

    standoff_mm: float
    length_mm: float
    radius_mm: float
    wrist_in_flange_mm: tuple[float, float, float]
    wrist_radius_mm: float
    forearm_mm: float = 0.0
    forearm_radius_mm: float = 0.0

    @classmethod
    def default(cls) -> StraightGun:
        """The robot module's default gun on its default robot, with its forearm in line."""
        gun = Gun()
        table = builtin_table(DEFAULT_ROBOT)
        wrist, radius = dh_last_link(table)
        forearm, forearm_radius = dh_forearm(table)
        w = (float(wrist[0]), float(wrist[1]), float(wrist[2]))
        return cls(STANDOFF_MM, gun.length_mm, gun.radius_mm, w, radius, forearm, forearm_radius)

    def rolls(self) -> int:
        """Rolls to check: one when the wrist lies on the gun's axis (the roll moves nothing)."""
        return 1 if math.hypot(*self.wrist_in_flange_mm[:2]) < 1e-6 else 8


def _perpendicular(d: np.ndarray) -> np.ndarray:
    """A unit vector ⟂ each row of ``d``."""
    helper = np.where(np.abs(d[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    return unit_rows(np.cross(d, helper))


def tool_spheres(poses: np.ndarray, gun: StraightGun) -> tuple[np.ndarray, np.ndarray]:
    """Sphere centres ``(N, R, M, 3)`` (R rolls) covering the gun body, the last link and
    the forearm in line with them of poses ``(N, 6)``, and their radii ``(M,)``."""
    p, d = poses[:, :3], unit_rows(poses[:, 3:6])
    e1 = _perpendicular(d)
    e2 = np.cross(d, e1)
    phi = 2.0 * math.pi * np.arange(gun.rolls()) / gun.rolls()
    rolls = np.cos(phi)[None, :, None] * e1[:, None] + np.sin(phi)[None, :, None] * e2[:, None]
    nozzle = p - gun.standoff_mm * d
    flange, wrist = tool_line(
        nozzle, d, rolls, gun.length_mm, 0.0, np.asarray(gun.wrist_in_flange_mm)
    )
    n, r = rolls.shape[:2]
    elbow = wrist - gun.forearm_mm * d[:, None, :]  # the forearm continuing the gun's line
    starts = np.stack([np.broadcast_to(nozzle[:, None], rolls.shape), flange, wrist], axis=2)
    ends = np.stack([flange, wrist, elbow], axis=2)
    radii = np.array([gun.radius_mm, gun.wrist_radius_mm, gun.forearm_radius_mm])
    if gun.forearm_mm <= 0 or gun.forearm_radius_mm <= 0:
        starts, ends, radii = starts[:, :, :2], ends[:, :, :2], radii[:2]
    k = len(radii)
    centres, rad, _ = capsule_spheres(starts.reshape(n * r, k, 3), ends.reshape(n * r, k, 3), radii)
    return centres.reshape(n, r, -1, 3), rad


def surface_grid(vertices: np.ndarray, faces: np.ndarray, edge_mm: float) -> np.ndarray:
    """Points on every triangle at the nodes of its regular subdivision into triangles with
    edges <= ``edge_mm`` (duplicates along shared edges kept): every point of the surface
    lies within ``edge_mm / √3`` of one of them."""
    tri = np.asarray(vertices, float)[np.asarray(faces)]
    longest = np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2).max(axis=1)
    n_div = np.maximum(1, np.ceil(longest / edge_mm - 1e-9)).astype(int)
    out = [np.asarray(vertices, float)]
    for n in np.unique(n_div):
        i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
        keep = i + j <= n
        w = np.stack([i[keep], j[keep], n - i[keep] - j[keep]], axis=1) / n  # (P, 3)
        out.append(np.einsum("pk,tkc->tpc", w, tri[n_div == n]).reshape(-1, 3))
    return np.concatenate(out)


class ToolClearance:
    """Tool-line queries against one part mesh (mm): a fast stricter test on a grid of surface
    points and the exact one (:class:`SurfaceDistance` on a subdivided copy, built when first
    asked)."""

    def __init__(self, mesh, gun: StraightGun | None = None) -> None:
        from scipy.spatial import cKDTree

        self.gun = gun or StraightGun.default()
        self._vertices = np.asarray(mesh.vertices, float)
        self._faces = np.asarray(mesh.faces)
        # exact duplicates (shared edges, the vertices) change no distance
        grid = np.unique(surface_grid(self._vertices, self._faces, SUBDIVIDE_MM), axis=0)
        # sliding-midpoint splits without shrunk boxes: 7x faster queries than the median
        # splits on the slivers' clustered grid points (the same nearest point)
        self.tree = cKDTree(grid, balanced_tree=False, compact_nodes=False)
        self.slack_mm = SUBDIVIDE_MM / math.sqrt(3.0)
        self._lo, self._hi = self._vertices.min(axis=0), self._vertices.max(axis=0)
        self._exact: SurfaceDistance | None = None
        self._field = _distance_field(grid, self._lo, self._hi)

    def exact_surface(self) -> SurfaceDistance:
        if self._exact is None:
            import trimesh

            v, f = trimesh.remesh.subdivide_to_size(self._vertices, self._faces, SUBDIVIDE_MM)
            self._exact = SurfaceDistance(v, f)
        return self._exact

    def hits(self, poses: np.ndarray, margin_mm: float = 0.0, exact: bool = True) -> np.ndarray:
        """``(N,)`` bool: some sphere of the tool line at a pose comes closer to the part than
        its radius plus ``margin_mm`` (at any roll).

        ``exact=False`` is the fast, stricter test the generators use: a sphere counts as a
        hit when a grid point (:func:`surface_grid`) lies within its radius + margin +
        ``SUBDIVIDE_MM / √3``, so what it calls clear the exact test calls clear with at least
        ``margin_mm`` to spare.
        """
        poses = np.asarray(poses, float).reshape(-1, 6)
        if not len(poses):
            return np.zeros(0, dtype=bool)
        centres, rad = tool_spheres(poses, self.gun)
        hit = np.zeros(len(poses), dtype=bool)
        # A pose is a hit when any of its spheres is: the radius groups are asked in turn, the
        # gun body at the nozzle first, and only for the poses no earlier group has hit (the
        # plan's lean-out search asks mostly poses that fail; the same answer as asking every
        # sphere, tested).
        for r in np.unique(rad):
            live = np.flatnonzero(~hit)
            if not len(live):
                break
            cols = rad == r
            pts = centres[live][:, :, cols].reshape(-1, 3)
            near = self._near(pts, float(r) + margin_mm, exact)
            hit[live] = near.reshape(len(live), -1).any(axis=1)
        return hit

    def _near(self, pts: np.ndarray, within_mm: float, exact: bool) -> np.ndarray:
        """``(n,)`` bool: the part comes within ``within_mm`` of each point (exactly, or by the
        fast stricter grid test of :meth:`hits`)."""
        if exact:
            return np.asarray(self.exact_surface().near(pts, within_mm), dtype=bool)
        bound = within_mm + self.slack_mm
        near = np.zeros(len(pts), dtype=bool)
        ask = np.flatnonzero(np.all((pts > self._lo - bound) & (pts < self._hi + bound), axis=1))
        # the distance field settles the spheres clearly in or out (the same answer); a sphere
        # beside a coarse mesh's slivers (thousands of grid points per triangle) took the KD
        # tree ~10-40 µs, and the plan's lean-out search asks millions on a container
        origin, cell, dist = self._field
        idx = np.floor((pts[ask] - origin) / cell).astype(np.int64)
        inside = np.all((idx >= 0) & (idx < np.asarray(dist.shape)), axis=1)
        d = np.full(len(ask), np.nan)
        d[inside] = dist[tuple(idx[inside].T)]
        spread = cell * math.sqrt(3.0) + 1e-6
        near[ask[d + spread < bound]] = True
        ask = ask[~inside | ((d - spread < bound) & (d + spread >= bound))]
        d_v, _ = self.tree.query(pts[ask], distance_upper_bound=bound)
        near[ask] = d_v < bound
        return near


def _distance_field(
    points: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> tuple[np.ndarray, float, np.ndarray]:
    """``(origin, cell, D)``: per voxel of a grid over ``[lo, hi]`` (one voxel of margin), the
    centre distance (mm) to the nearest voxel holding one of ``points`` (:data:`VOXEL_MM`)."""
    from scipy.ndimage import distance_transform_edt

    size = np.maximum(hi - lo, 1e-6)
    cell = VOXEL_MM
    while float(np.prod(np.ceil(size / cell) + 3)) > MAX_VOXELS:
        cell *= 1.25
    origin = lo - cell
    shape = (np.ceil(size / cell) + 3).astype(np.int64)
    idx = np.clip(np.floor((points - origin) / cell).astype(np.int64), 0, shape - 1)
    free = np.ones(tuple(shape), dtype=bool)
    free[tuple(idx.T)] = False
    return origin, cell, distance_transform_edt(free) * cell
