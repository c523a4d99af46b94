"""``--base auto``: the robot base pose (and track placement) that runs the most of a program.

Candidates stand on rings around the part (8 directions; several distances from its side and
heights), facing the part's centre; with a track, the track runs past the part's side,
perpendicular to the facing direction and centred on the part. A cheap test ranks them (share of
nozzle targets inside the arm's reach shell, base outside the part), then the best few are
checked for real — IK with continuity and collisions on an evenly thinned copy of the program —
and the candidate with the most poses passing every check wins (ties: the nearer one).
"""

from __future__ import annotations

import logging
import math
from typing import Any

import numpy as np

from paintnet.program import Program, Timing
from paintnet.robot.model import RobotModel

log = logging.getLogger(__name__)

DIRECTIONS = 8
GAPS_MM = (200.0, 450.0, 750.0, 1100.0, 1500.0)
FULL_CHECKS = 3


def thin_program(program: Program, max_poses: int) -> Program:
    """Every k-th pose of every stroke (first and last kept), about ``max_poses`` in all."""
    if program.num_poses <= max_poses:
        return program
    k = int(math.ceil(program.num_poses / max_poses))
    strokes = []
    for s in program.strokes():
        idx = np.unique(np.append(np.arange(0, len(s), k), len(s) - 1))
        strokes.append(s[idx])
    return Program.from_strokes(strokes, program.stroke_ids.tolist())


def _shell(robot: RobotModel) -> tuple[float, float]:
    """Flange distances from the first arm joint over sampled configurations (low, max)."""
    rng = np.random.default_rng(1)
    arm = 1 if robot.track_mm is not None else 0
    d = []
    for _ in range(300):
        q = rng.uniform(robot.lower, robot.upper)
        o = robot.origins_mm(q)
        d.append(np.linalg.norm(o[-2] - o[arm]))
    return float(np.percentile(d, 2)), float(np.max(d))


def candidates(
    robot: RobotModel, nozzles: np.ndarray, part_lo: np.ndarray, part_hi: np.ndarray
) -> list[Any]:
    """Base poses around the part's bounding box (see the module docstring)."""
    from paintnet.robot.check import BasePose

    centre = 0.5 * (part_lo + part_hi)
    half = 0.5 * (part_hi - part_lo)
    shoulder_z = float(
        robot.origins_mm(np.clip(np.zeros(robot.nq), robot.lower, robot.upper))[
            2 if robot.track_mm is not None else 1, 2
        ]
    )
    heights = {centre[2] - shoulder_z + dz for dz in (-1200.0, -600.0, -200.0, 200.0, 600.0)}
    out = []
    for j in range(DIRECTIONS):
        phi = 2 * math.pi * j / DIRECTIONS
        u = np.array([math.cos(phi), math.sin(phi)])
        # Distance from the centre to the box side along u.
        side = float(
            np.min(np.where(np.abs(u) > 1e-9, half[:2] / np.maximum(np.abs(u), 1e-9), np.inf))
        )
        yaw = math.degrees(phi + math.pi)  # base x axis towards the part
        for gap in GAPS_MM:
            xy = centre[:2] + (side + gap) * u
            for z in sorted(heights):
                if robot.track_mm is not None:
                    # Track along base +y, centred on the part: start half a track to base −y.
                    ty = np.array([-math.sin(math.radians(yaw)), math.cos(math.radians(yaw))])
                    xy_start = xy - 0.5 * robot.track_mm * ty
                    out.append(BasePose(float(xy_start[0]), float(xy_start[1]), float(z), yaw))
                else:
                    out.append(BasePose(float(xy[0]), float(xy[1]), float(z), yaw))
    return out


def _proxy(
    robot: RobotModel,
    base: Any,
    flanges: np.ndarray,
    axes: np.ndarray,
    shell: tuple[float, float],
) -> np.ndarray:
    """``(M,)`` bool: flange point inside the arm's reach shell from this base, and the spray
    axis not pointing back at the arm (a wrist bends ~120° at most)."""
    p = base.to_base(flanges)
    if robot.track_mm is not None:
        p = p.copy()
        p[:, 1] -= np.clip(p[:, 1], 0.0, robot.track_mm)
    arm = 1 if robot.track_mm is not None else 0
    origin = robot.origins_mm(np.clip(np.zeros(robot.nq), robot.lower, robot.upper))[arm]
    v = p - origin
    r = np.linalg.norm(v, axis=1)
    facing = np.sum((axes @ base.rotation()) * v, axis=1) / np.maximum(r, 1e-9)
    lo, hi = shell
    return (r > 1.1 * lo) & (r < 0.95 * hi) & (facing > -0.3)


def _subprogram(program: Program, strokes: np.ndarray) -> Program:
    all_strokes = program.strokes()
    return Program.from_strokes(
        [all_strokes[k] for k in strokes], [int(program.stroke_ids[k]) for k in strokes]
    )


def _ok_per_stroke(status: np.ndarray, program: Program) -> np.ndarray:
    ok = (status == "ok").astype(float)
    return np.bincount(program.stroke_index, ok, program.num_strokes) / program.stroke_lengths


def auto_stations(
    robot: RobotModel,
    program: Program,
    mesh: Any,
    timing: Timing,
    collider: Any,
    cfg: Any,
    stations: int = 1,
) -> tuple[list[Any], np.ndarray, float]:
    """Base poses (one per station) and each stroke's station, chosen greedily.

    Station 1 is the base running the most of the (thinned) program; each next station the base
    running the most of the strokes that no earlier station runs completely. Every stroke then
    goes to the station that runs the largest share of it. Returns the bases, the station index
    of every stroke ``(S,)`` and the share of thinned poses passing every check.
    """
    from paintnet.robot.check import evaluate

    d = program.poses[:, 3:6]
    nozzles = program.poses[:, :3] - cfg.standoff_mm * d
    pts = nozzles if mesh is None else np.vstack([nozzles, np.asarray(mesh.vertices)])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    shell = _shell(robot)
    cands = candidates(robot, nozzles, lo, hi)
    margin = 150.0
    outside = [
        c
        for c in cands
        if not (
            lo[0] - margin < c.x_mm < hi[0] + margin and lo[1] - margin < c.y_mm < hi[1] + margin
        )
    ]
    cands = outside or cands
    thin = thin_program(program, cfg.placement_poses)
    flanges = thin.poses[:, :3] - (cfg.standoff_mm + cfg.gun_length_mm) * thin.poses[:, 3:6]
    axes = thin.poses[:, 3:6]
    proxies = np.array([_proxy(robot, c, flanges, axes, shell) for c in cands])  # (C, M)
    bases: list[Any] = []
    share = np.zeros((0, thin.num_strokes))
    todo = np.arange(thin.num_strokes)
    for _ in range(max(1, stations)):
        sub = _subprogram(thin, todo)
        mask = np.isin(thin.stroke_index, todo)
        order = np.argsort(-proxies[:, mask].sum(axis=1), kind="stable")
        best, best_ok, best_share = cands[order[0]], -1.0, np.zeros(len(todo))
        for ci in order[:FULL_CHECKS]:
            status, _, _ = evaluate(robot, sub, cands[ci], timing, collider, cfg)
            per = _ok_per_stroke(status, sub)
            ok = float(np.sum(per * sub.stroke_lengths))
            log.debug("base %s: %d ok of %d", cands[ci], ok, sub.num_poses)
            if ok > best_ok + 1e-9:
                best, best_ok, best_share = cands[ci], ok, per
            if best_ok >= sub.num_poses:
                break
        row = np.zeros(thin.num_strokes)
        row[todo] = best_share
        bases.append(best)
        share = np.vstack([share, row])
        todo = np.flatnonzero(share.max(axis=0) < 1.0)
        if not len(todo):
            break
    assign = np.argmax(share, axis=0)
    score = float(np.sum(share.max(axis=0) * thin.stroke_lengths) / thin.num_poses)
    log.info(
        "auto base: %d station(s) %s, %.1f %% of %d thinned poses pass",
        len(bases),
        bases,
        100 * score,
        thin.num_poses,
    )
    return bases, assign.astype(np.int64), score
