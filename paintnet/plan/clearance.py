"""Which poses a gun can take: the standoff free, the nozzle clear of every surface of the part.

The simulator's transfer is a point source that conserves paint (``(h/s)²`` at distance ``s``
from the nozzle, :mod:`paintnet.sim.deposition`): a surface that passes close to the nozzle
inside the cone takes the paint of the whole solid angle it intercepts, so a pass whose nozzle
grazes another panel lays a hot stripe (held-out shelf 0016: up to 1 327 µm on 0.05 % of the
area, film CV 0.953, docs/PLANNING.md) — physically too (a gun that close floods the panel, or
hits it). Checking only the standoff segment (deposit point → nozzle) misses it: the pass ran
along the inner side of a cell and on past its end, its nozzle a few millimetres from the
top panel's face. So every pose must also keep its nozzle ``nozzle_clearance_mm`` from every
surface (and, optionally, a straight gun body — a cylinder behind the nozzle along the spray
axis — its radius clear). With the nozzle at least ``c`` from every surface, no surface point
gets more than ``(h/c)²`` times the standoff plane's rate; the default ``c = h/2`` (60 mm)
caps that gain at 4 and leaves every pose on a convex part as it was (there the nozzle is at
least ``h·cos(max tilt)`` ≥ 104 mm from the part).

A pose that fails is given other directions within the tilt cone, in order (the first that
passes is kept; none: the pose is dropped): the callers' own fallbacks (the inward normal, the
patch normal), then the direction tilted by half and then all of the maximum tilt *towards* the
near surface, which swings the nozzle away from it (into an inside corner: the gun leans out).

The nozzle is not the whole tool: with ``tool_line`` (default) the straight gun, the robot's last
link and its forearm held in line behind it (:class:`paintnet.robot.tool.ToolClearance`, the
generator's own test) must clear the part too, and a pose no direction above clears leans out
by the least tilt that does, up to ``lean_max_deg`` (:meth:`PoseCheck.lean_out`): out of a shelf
cell through its open front, over the rim of a bin.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from paintnet.config_keys import JsonConfig, setting
from paintnet.geometry.distance import SurfaceDistance
from paintnet.geometry.poses import unit_rows

TOOL_MARGIN_MM = 1.0
"""The tool line's margin, as the generator's (:data:`paintnet.robot.aim.CLEAR_MARGIN_MM`)."""
LEAN_STEP_DEG = 5.0
LEAN_AZIMUTHS = 8


@dataclass(frozen=True)
class ClearanceConfig(JsonConfig):
    """How far the gun keeps from the part (mm)."""

    CONFIG_NAME = "clearance config"

    nozzle_clearance_mm: float = setting(
        60.0, "least distance from the nozzle to any surface of the part (0: off)", low=0
    )
    gun_length_mm: float = setting(
        0.0, "straight gun body behind the nozzle checked against the part (0: off)", low=0
    )
    gun_radius_mm: float = setting(40.0, "radius of that gun body", low=0, low_open=True)
    """Default as the robot check's gun (``ReachConfig`` in :mod:`paintnet.robot.cell`). The
    body is off by default: angled gun heads leave it elsewhere, and ``paintnet reach`` checks
    the whole gun and arm."""
    sketch_nozzle_clearance_mm: float = setting(
        40.0,
        "least nozzle distance from the part for the sketch's own poses (the gun's radius: "
        "an expert reaching into a shelf cell keeps only its gun clear)",
        low=0,
    )
    """A given program's pose is kept where the gun physically fits; the stricter
    ``nozzle_clearance_mm`` (a bound on the deposition gain near the nozzle) is for the passes
    the plan adds. At 60 mm 7 % of a held-out shelf expert's poses (seed 9091) failed and its
    strokes were cut into pieces; at 40 mm all pass (docs/PLANNING.md)."""
    tool_line: bool = setting(
        True,
        "keep the straight gun, the robot's last link and its forearm in line behind the "
        "nozzle clear of the part (robot/tool.py), leaning out up to lean_max_deg where needed",
    )
    """The robot check found a third of a shelf plan's poses with the gun or the arm in the
    part when only the nozzle was kept clear (issue #23); the generator's experts keep this
    line clear, and so does every pose the plan writes."""
    lean_max_deg: float = setting(
        70.0,
        "largest tilt from the inward normal a pose leans out by to clear the tool line",
        low=0,
        high=85,
    )


class PoseCheck:
    """Clearance of poses (deposit points + unit spray directions) on one part.

    ``surface``: the simulator's evaluation surface (its occluder answers the standoff segment,
    its triangles the clearance); ``mesh``: the part (a nozzle inside a closed part is refused);
    ``max_tilt_deg``: the cone around the inward normal the away tilts stay in (the refine
    stage's).
    """

    def __init__(
        self,
        surface,
        mesh,
        standoff_mm: float,
        cfg: ClearanceConfig | None = None,
        max_tilt_deg: float = 30.0,
    ):
        self.cfg = cfg or ClearanceConfig()
        self.max_tilt_rad = math.radians(max_tilt_deg)
        self.surface = surface
        self.mesh = mesh
        self.standoff_mm = float(standoff_mm)
        self.dist = SurfaceDistance(surface.vertices, surface.faces)
        self.watertight = bool(getattr(mesh, "is_watertight", False))
        self._tool: list[Any] = [None]  # shared with for_sketch()'s copy
        self._blocked_box: list[Any] = [None]  # (tree, dirs, radius, cos); shared like _tool
        self.tool_certain = False
        """Tool line refused only where it certainly hits (a surface point inside a sphere):
        the sketch's own poses, which the fast test's slack would cut where a gun fits."""

    @property
    def tool(self):
        """The part's :class:`~paintnet.robot.tool.ToolClearance` (built when first asked)."""
        if self._tool[0] is None:
            from paintnet.robot.tool import ToolClearance

            self._tool[0] = ToolClearance(self.mesh)
        return self._tool[0]

    def for_sketch(self) -> PoseCheck:
        """The same check with the sketch's nozzle clearance (shares the distance structure)."""
        other = copy.copy(self)
        other.cfg = replace(self.cfg, nozzle_clearance_mm=self.cfg.sketch_nozzle_clearance_mm)
        other.tool_certain = True
        return other

    def block(
        self, points: np.ndarray, dirs: np.ndarray, radius_mm: float, angle_deg: float
    ) -> None:
        """Refuse from now on every pose within ``radius_mm`` of one of ``points`` whose spray
        direction is within ``angle_deg`` of that pose's (``dirs``): poses the robot cell could
        not run (:mod:`paintnet.plan.cell`), added to those blocked before. Shared with
        :meth:`for_sketch`'s copy."""
        from scipy.spatial import cKDTree

        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        dirs = unit_rows(np.asarray(dirs, dtype=np.float64).reshape(-1, 3))
        if self._blocked_box[0] is not None:
            old = self._blocked_box[0]
            points = np.concatenate([old[0].data, points])
            dirs = np.concatenate([old[1], dirs])
        if len(points):
            self._blocked_box[0] = (
                cKDTree(points),
                dirs,
                radius_mm,
                math.cos(math.radians(angle_deg)),
            )

    @property
    def num_blocked(self) -> int:
        b = self._blocked_box[0]
        return 0 if b is None else len(b[1])

    def blocked(self, points: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        """``(n,)`` bool: near a blocked pose and aimed alike (:meth:`block`)."""
        b = self._blocked_box[0]
        out = np.zeros(len(points), dtype=bool)
        if b is None or not len(points):
            return out
        tree, bdirs, radius, cos = b
        for i, nb in enumerate(tree.query_ball_point(points, radius)):
            if nb:
                out[i] = bool((bdirs[nb] @ dirs[i] >= cos).any())
        return out

    def segment_clear(self, points: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        """``(n,)`` bool: the segment from 1 mm off each deposit point back to its nozzle is clear."""
        if len(points) == 0:
            return np.zeros(0, dtype=bool)
        back = -unit_rows(dirs)
        lengths = np.full(len(points), self.standoff_mm - 1.0)
        return ~np.asarray(self.surface.occluder.blocked(points + back, back, lengths), bool)

    def clear(self, points: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        """``(n,)`` bool: standoff segment free, nozzle (and gun body) clear of the part."""
        points = np.asarray(points, dtype=np.float64)
        dirs = unit_rows(np.asarray(dirs, dtype=np.float64))
        ok = self.segment_clear(points, dirs)
        if self._blocked_box[0] is not None and ok.any():
            i = np.flatnonzero(ok)
            ok[i] = ~self.blocked(points[i], dirs[i])
        c = self.cfg.nozzle_clearance_mm
        nozzles = points - self.standoff_mm * dirs
        if c > 0 and ok.any():
            i = np.flatnonzero(ok)
            ok[i] = ~self.dist.near(nozzles[i], c)
        if self.cfg.gun_length_mm > 0 and ok.any():
            i = np.flatnonzero(ok)
            ok[i] = self._body_clear(nozzles[i], dirs[i])
        if self.watertight and ok.any():
            i = np.flatnonzero(ok)
            ok[i] = ~np.asarray(self.mesh.contains(nozzles[i]), dtype=bool)
        if self.cfg.tool_line and ok.any():
            i = np.flatnonzero(ok)
            poses = np.concatenate([points[i], dirs[i]], axis=1)
            margin = -self.tool.slack_mm if self.tool_certain else TOOL_MARGIN_MM
            ok[i] = ~self.tool.hits(poses, margin, exact=False)
        return ok

    def lean_out(
        self, points: np.ndarray, inward: np.ndarray, wanted: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(dirs, ok)``: per pose the least tilt from ``inward`` (grid of ``LEAN_STEP_DEG`` up
        to ``lean_max_deg``, :data:`LEAN_AZIMUTHS` azimuths) at which the pose is :meth:`clear`,
        the azimuth nearest ``wanted`` first: a painter leans the gun out of a cell or over a
        rim by the least angle (as the generator's experts do, :mod:`paintnet.robot.aim`)."""
        inward = unit_rows(inward)
        wanted = unit_rows(wanted)
        n = len(points)
        out = inward.copy()
        ok = np.zeros(n, dtype=bool)
        if n == 0:
            return out, ok
        e1 = np.cross(inward, np.where(np.abs(inward[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]]))
        e1 = unit_rows(e1)
        e2 = np.cross(inward, e1)
        phi = 2.0 * math.pi * np.arange(LEAN_AZIMUTHS) / LEAN_AZIMUTHS
        az = np.cos(phi)[None, :, None] * e1[:, None] + np.sin(phi)[None, :, None] * e2[:, None]
        pref = np.argsort(-np.einsum("naj,nj->na", az, wanted), axis=1)  # nearest first
        az = np.take_along_axis(az, pref[:, :, None], axis=1)
        for deg in np.arange(LEAN_STEP_DEG, self.cfg.lean_max_deg + 1e-9, LEAN_STEP_DEG):
            todo = np.flatnonzero(~ok)
            if not len(todo):
                break
            t = math.radians(deg)
            cand = unit_rows(
                (math.cos(t) * inward[todo][:, None] + math.sin(t) * az[todo]).reshape(-1, 3)
            )
            good = self.clear(np.repeat(points[todo], LEAN_AZIMUTHS, axis=0), cand)
            good = good.reshape(len(todo), LEAN_AZIMUTHS)
            has = good.any(axis=1)
            first = np.argmax(good, axis=1)
            rows = todo[has]
            out[rows] = cand.reshape(len(todo), LEAN_AZIMUTHS, 3)[has, first[has]]
            ok[rows] = True
        return out, ok

    def _body_clear(self, nozzles: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        r, length = self.cfg.gun_radius_mm, self.cfg.gun_length_mm
        t = np.linspace(0.0, length, int(math.ceil(length / (0.5 * r))) + 1)
        centres = nozzles[:, None, :] - t[None, :, None] * dirs[:, None, :]
        hit = self.dist.near(centres.reshape(-1, 3), r).reshape(len(nozzles), len(t))
        return np.asarray(~hit.any(axis=1), dtype=bool)

    def away_tilts(self, points: np.ndarray, inward: np.ndarray) -> list[np.ndarray]:
        """Directions tilted from ``inward`` by half and all of the maximum tilt towards the
        surface nearest each nozzle (the nozzle swings away from it)."""
        inward = unit_rows(inward)
        nozzles = points - self.standoff_mm * inward
        _, j = self.dist.nearest_vertex(nozzles)
        away = nozzles - self.dist.vertices[j]
        away = away - np.einsum("ij,ij->i", away, inward)[:, None] * inward
        ok = np.linalg.norm(away, axis=1) > 1e-6
        away = unit_rows(np.where(ok[:, None], away, 0.0))
        out = []
        for a in (0.5 * self.max_tilt_rad, self.max_tilt_rad):
            d = math.cos(a) * inward - math.sin(a) * away
            out.append(unit_rows(np.where(ok[:, None], d, inward)))
        return out

    def first_clear(
        self,
        points: np.ndarray,
        dirs: np.ndarray,
        fallbacks: Sequence[np.ndarray],
        inward: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(dirs, ok)``: each pose's first clear direction of ``dirs``, then ``fallbacks``
        (each ``(n, 3)``), then :meth:`away_tilts` of ``inward``; ``ok`` False: none is."""
        d = unit_rows(np.array(dirs, dtype=np.float64, copy=True))
        ok = self.clear(points, d)
        tries: list[np.ndarray | None] = list(fallbacks)
        if self.cfg.nozzle_clearance_mm > 0 or self.cfg.gun_length_mm > 0:
            tries.append(None)  # placeholder: the away tilts, computed only if still needed
        for alt in tries:
            retry = np.flatnonzero(~ok)
            if len(retry) == 0:
                break
            if alt is None:
                for tilt in self.away_tilts(points[retry], inward[retry]):
                    rr = retry[~ok[retry]]
                    if len(rr) == 0:
                        break
                    sub = np.searchsorted(retry, rr)
                    good = self.clear(points[rr], tilt[sub])
                    d[rr[good]] = tilt[sub[good]]
                    ok[rr[good]] = True
                continue
            alt = np.broadcast_to(alt, d.shape)
            good = self.clear(points[retry], alt[retry])
            d[retry[good]] = alt[retry[good]]
            ok[retry[good]] = True
        retry = np.flatnonzero(~ok)
        if self.cfg.tool_line and len(retry):
            lean, good = self.lean_out(points[retry], inward[retry], d[retry])
            d[retry[good]] = lean[good]
            ok[retry[good]] = True
        return d, ok
