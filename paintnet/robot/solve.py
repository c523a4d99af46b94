"""Every pose of a program solved and checked from one base pose (no placement, no report).

IK along each stroke with continuity (each pose seeded from its neighbour; a stroke whose
solution jumps, leaves the joint limits or fails is retried from other start configurations,
i.e. other rolls and arm configurations), then per pose the checks of
:mod:`paintnet.robot.check` in their order. Used by the placement search and the check itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from paintnet.program import Program, Timing
from paintnet.robot.cell import BasePose, ReachConfig
from paintnet.robot.collide import capsule_spheres
from paintnet.robot.ik import seeds, solve_ik
from paintnet.robot.model import RobotModel
from paintnet.robot.roll import (
    candidate_rolls,
    choose_rolls,
    roll_angles,
    roll_basis,
    tool_line_hits,
)


@dataclass
class _Solution:
    q: np.ndarray
    converged: np.ndarray
    pos_err: np.ndarray
    ax_err: np.ndarray
    limited: np.ndarray  # unconverged with a joint stopped at its limit


def _limit_margin(robot: RobotModel, q: np.ndarray) -> float:
    """Smallest distance to a joint limit, as a fraction of that joint's range."""
    span = np.maximum(robot.upper - robot.lower, 1e-9)
    return float(np.min(np.minimum(q - robot.lower, robot.upper - q) / span))


def _start_candidates(
    robot: RobotModel,
    nozzle: np.ndarray,
    axis: np.ndarray,
    starts: list[np.ndarray],
    cfg: ReachConfig,
    roll_ref: np.ndarray | None = None,
) -> list[np.ndarray]:
    """Distinct solutions of a stroke's first pose from every start, best limit margin first.

    This is the roll (and arm configuration) search: each start converges to another point of
    the pose's one-parameter family of solutions."""
    found: list[tuple[float, np.ndarray]] = []
    for q0 in starts:
        r = solve_ik(
            robot, nozzle, axis, q0, max_iter=100, position_tol_mm=cfg.position_tol_mm,
            axis_tol_rad=math.radians(cfg.axis_tol_deg), roll_ref=roll_ref,
        )  # fmt: skip
        if not r.converged:
            continue
        if any(np.max(np.abs(r.q - q)) < 0.05 for _, q in found):
            continue
        found.append((_limit_margin(robot, r.q), r.q))
        if len(found) >= max(1, cfg.stroke_tries) + 1:
            break
    found.sort(key=lambda t: -t[0])
    return [q for _, q in found]


def _solve_stroke(
    robot: RobotModel,
    nozzle: np.ndarray,
    axis: np.ndarray,
    starts: list[np.ndarray],
    far: np.ndarray,
    cfg: ReachConfig,
    roll_ref: np.ndarray | None = None,
) -> _Solution:
    """IK along one stroke, continuing each pose from its neighbour, from the best start
    configurations of its first reachable pose; the run with the fewest failed poses wins.
    ``roll_ref`` ``(n, 3)``: the tool x axis to pursue at each pose (base frame; None: free)."""
    n = len(nozzle)
    tol_ax = math.radians(cfg.axis_tol_deg)
    flip = math.radians(cfg.flip_deg)
    empty = _Solution(
        np.full((n, robot.nq), np.nan),
        np.zeros(n, bool),
        np.full(n, np.inf),
        np.full(n, np.inf),
        np.zeros(n, bool),
    )
    todo = np.flatnonzero(~far)
    if not len(todo):
        return empty
    first = int(todo[0])
    ref = [None] * n if roll_ref is None else list(roll_ref)
    cands = _start_candidates(robot, nozzle[first], axis[first], starts, cfg, ref[first])
    if not cands:  # the first pose has no solution: continue from the starts themselves
        cands = starts[:1]
    best, best_bad = empty, n + 1
    for q_start in cands[: max(1, cfg.stroke_tries)]:
        q = np.full((n, robot.nq), np.nan)
        conv = np.zeros(n, dtype=bool)
        pe, ae = np.full(n, np.inf), np.full(n, np.inf)
        limited = np.zeros(n, dtype=bool)
        seed, bad, last_ok = q_start, 0, None
        for i in todo:
            r = solve_ik(
                robot, nozzle[i], axis[i], seed, max_iter=25,
                position_tol_mm=cfg.position_tol_mm, axis_tol_rad=tol_ax, roll_ref=ref[i],
            )  # fmt: skip
            ok = r.converged
            limited[i] = not r.converged and r.at_limit(robot)
            if r.converged:
                q[i], conv[i], pe[i], ae[i] = r.q, True, r.position_error_mm, r.axis_error_rad
                if last_ok is not None:
                    dq = np.abs(r.q - last_ok)
                    if robot.track_mm is not None:
                        dq[0] = 0.0
                    ok = ok and float(dq.max()) <= flip
                seed = last_ok = r.q
            bad += 0 if ok else 1
            if bad >= best_bad:  # cannot beat the best run any more
                break
        bad += int(np.sum(far))
        if bad < best_bad:
            best, best_bad = _Solution(q, conv, pe, ae, limited), bad
        if bad == int(np.sum(far)) or bad > n // 2:
            break  # done, or mostly out of reach from this base: other starts will not help
    return best


def _margins(robot: RobotModel, q: np.ndarray, reach_mm: float) -> np.ndarray:
    """Smallest singular value of the arm Jacobian, positions scaled by the reach (1 = far)."""
    out = np.full(len(q), np.nan)
    for i in np.flatnonzero(np.all(np.isfinite(q), axis=1)):
        _, _, jac = robot.tcp_and_jacobian(q[i])
        j = jac.copy()
        j[:3] /= reach_mm
        if robot.track_mm is not None:
            j = j[:, 1:]
        out[i] = np.linalg.svd(j, compute_uv=False)[-1]
    return out


def _collisions(
    robot: RobotModel, q: np.ndarray, base: BasePose, collider: Any, cfg: ReachConfig
) -> np.ndarray:
    """``(N,)`` bool: the gun body or an arm link meets the part at joints ``q``."""
    hit = np.zeros(len(q), dtype=bool)
    idx = np.flatnonzero(np.all(np.isfinite(q), axis=1))
    if collider is None or not len(idx):
        return hit
    origins = np.stack([base.to_part(robot.origins_mm(q[i])) for i in idx])  # (n, J, 3)
    starts, ends = origins[:, :-1], origins[:, 1:]
    # Segments: joint i → joint i+1 (the link after joint i), last joint → flange, then the gun.
    radii = np.append(robot.link_radius_mm[: starts.shape[1] - 1], cfg.gun_radius_mm)
    length = np.linalg.norm(ends - starts, axis=2).max(axis=0)
    keep = (length > 1e-6) & (radii > 0)  # a zero-radius capsule touches nothing
    centres, rad, _ = capsule_spheres(starts[:, keep], ends[:, keep], radii[keep])
    dist = collider.surface_distance(centres.reshape(-1, 3)).reshape(len(idx), -1)
    touch = np.any(dist < rad[None, :], axis=1)
    # Buried: joint origins and the gun's axis inside a watertight part.
    gun = np.linspace(0.0, 1.0, 5)
    gun_pts = (
        origins[:, -2, None, :] + gun[None, :, None] * (origins[:, -1] - origins[:, -2])[:, None, :]
    )
    probe = np.concatenate([origins, gun_pts], axis=1)
    buried = collider.inside(probe.reshape(-1, 3)).reshape(len(idx), -1).any(axis=1)
    hit[idx] = touch | buried
    return hit


def _bad_poses(robot: RobotModel, sol: _Solution, hit: np.ndarray, cfg: ReachConfig) -> int:
    """Poses of one stroke that fail: unsolved, colliding or jumping from their neighbour."""
    dq = np.abs(np.diff(sol.q, axis=0))
    if robot.track_mm is not None and len(dq):
        dq[:, 0] = 0.0
    jump = np.nan_to_num(dq, nan=0.0).max(axis=1, initial=0.0) > math.radians(cfg.flip_deg)
    return int(np.sum(~sol.converged | hit) + np.sum(jump))


def _clear_roll(
    robot: RobotModel,
    base: BasePose,
    poses: np.ndarray,
    nozzle: np.ndarray,
    axis: np.ndarray,
    starts: list[np.ndarray],
    far: np.ndarray,
    sol: _Solution,
    collider: Any,
    cfg: ReachConfig,
) -> _Solution:
    """A stroke whose free-roll solution collides, solved again following the roll chosen for
    clearance (:mod:`paintnet.robot.roll`); the solution with fewer failing poses is kept."""
    hit = _collisions(robot, sol.q, base, collider, cfg)
    if not hit.any():
        return sol
    d = poses[:, 3:6]
    nozzle_w = poses[:, :3] - cfg.standoff_mm * d
    e1, e2 = roll_basis(d)
    rolls = candidate_rolls(e1, e2, cfg.roll_candidates)
    hits = tool_line_hits(
        collider, nozzle_w, d, rolls, cfg.gun_length_mm, cfg.gun_angle_deg, cfg.gun_radius_mm,
        robot.wrist_in_flange_mm, float(robot.link_radius_mm[-1]),
    )  # fmt: skip
    free_x = np.full((len(d), 3), np.nan)
    for i in np.flatnonzero(sol.converged):
        free_x[i] = robot.tool_pose(sol.q[i])[1][:, 0] @ base.rotation().T
    pick = choose_rolls(hits, roll_angles(free_x, e1, e2))
    ref = rolls[np.arange(len(d)), pick] @ base.rotation()
    alt = _solve_stroke(robot, nozzle, axis, starts, far, cfg, roll_ref=ref)
    alt_hit = _collisions(robot, alt.q, base, collider, cfg)
    if _bad_poses(robot, alt, alt_hit, cfg) < _bad_poses(robot, sol, hit, cfg):
        return alt
    return sol


def solve_program(
    robot: RobotModel,
    program: Program,
    base: BasePose,
    cfg: ReachConfig,
    collider: Any = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Joint solutions ``(N, nq)``, converged ``(N,)``, IK residuals (mm, rad) and
    stopped-at-a-limit ``(N,)`` for one base. With a ``collider`` and an angled gun head, a
    stroke that collides at the roll the solver chose is solved again at the roll chosen for
    clearance (:func:`_clear_roll`)."""
    d = program.poses[:, 3:6]
    nozzle_w = program.poses[:, :3] - cfg.standoff_mm * d
    nozzle = base.to_base(nozzle_w)
    axis = d @ base.rotation()
    far = _too_far(robot, nozzle)
    q = np.full((program.num_poses, robot.nq), np.nan)
    conv = np.zeros(program.num_poses, dtype=bool)
    pe = np.full(program.num_poses, np.inf)
    ae = np.full(program.num_poses, np.inf)
    limited = np.zeros(program.num_poses, dtype=bool)
    prev: np.ndarray | None = None
    for s, n in zip(program.stroke_starts, program.stroke_lengths):
        sl = slice(int(s), int(s + n))
        ok_first = np.flatnonzero(~far[sl])
        target = nozzle[sl][ok_first[0]] if len(ok_first) else nozzle[sl][0]
        starts = ([prev] if prev is not None else []) + seeds(robot, target)
        sol = _solve_stroke(robot, nozzle[sl], axis[sl], starts, far[sl], cfg)
        if collider is not None and cfg.gun_angle_deg > 0 and cfg.roll_candidates > 1:
            sol = _clear_roll(
                robot, base, program.poses[sl], nozzle[sl], axis[sl], starts, far[sl], sol,
                collider, cfg,
            )  # fmt: skip
        q[sl], conv[sl], pe[sl], ae[sl] = sol.q, sol.converged, sol.pos_err, sol.ax_err
        limited[sl] = sol.limited
        good = np.flatnonzero(sol.converged)
        if len(good):
            prev = sol.q[good[-1]]
    return q, conv, pe, ae, limited


def _too_far(robot: RobotModel, nozzle_base: np.ndarray) -> np.ndarray:
    """Poses no configuration can reach: farther from the shoulder line than the arm's reach."""
    reach = robot_reach_mm(robot)
    p = np.asarray(nozzle_base, float)
    if robot.track_mm is not None:
        y = np.clip(p[:, 1], 0.0, robot.track_mm)
        p = p - np.stack([np.zeros_like(y), y, np.zeros_like(y)], axis=1)
    return np.linalg.norm(p, axis=1) > 1.05 * reach


def robot_reach_mm(robot: RobotModel) -> float:
    """The arm's reach (sampled once per model, then kept on it)."""
    return robot.reach_mm()


def joint_seconds(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """``(N - 1,)`` seconds the slowest joint needs from pose i to i + 1 at its speed limit."""
    if len(q) < 2:
        return np.zeros(0)
    dq = np.nan_to_num(np.abs(np.diff(q, axis=0)), nan=0.0)
    return (dq / np.maximum(robot.max_speed[None, :], 1e-12)).max(axis=1)


def evaluate(
    robot: RobotModel,
    program: Program,
    base: BasePose,
    timing: Timing,
    collider: Any,
    cfg: ReachConfig,
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Statuses ``(N,)``, joints ``(N, nq)`` and extras (residuals, margins, times)."""
    n = program.num_poses
    q, conv, pe, ae, limited = solve_program(robot, program, base, cfg, collider)
    status = np.full(n, "ok", dtype=object)
    coll = _collisions(robot, q, base, collider, cfg)
    same = program.stroke_index[1:] == program.stroke_index[:-1]
    dq = np.abs(np.diff(q, axis=0)) if n > 1 else np.zeros((0, robot.nq))
    arm_dq = dq.copy()
    if robot.track_mm is not None and len(arm_dq):
        arm_dq[:, 0] = 0.0
    jump = np.zeros(n, dtype=bool)
    jump[1:] = same & (np.nan_to_num(arm_dq, nan=0.0).max(axis=1) > math.radians(cfg.flip_deg))
    dur = timing.interval_durations_s(program)
    need_t = joint_seconds(robot, q)
    fast = np.zeros(n, dtype=bool)
    fast[1:] = same & (need_t > dur * (1 + 1e-6) + 1e-9)
    reach = robot_reach_mm(robot)
    margin = _margins(robot, q, reach)
    singular = np.nan_to_num(margin, nan=1.0) < cfg.singular_margin
    for name, mask in (
        ("singular", singular),
        ("speed_limit", fast),
        ("wrist_flip", jump),
        ("collision", coll),
        ("unreachable", ~conv & ~limited),
        ("joint_limit", ~conv & limited),
    ):
        status[mask] = name
    extras = {
        "tcp_error_mm": np.where(conv, pe, np.nan),
        "axis_error_deg": np.where(conv, np.rad2deg(ae), np.nan),
        "margin": margin,
    }
    return status.astype(str), q, extras


def sub_timing(timing: Timing, strokes: np.ndarray, poses: np.ndarray | None = None) -> Timing:
    """The timing of a subset of strokes (per-stroke speeds follow their strokes); ``poses``:
    the indices of the subset's poses in the program (per-pose speeds follow their poses; None:
    the same poses, regrouped)."""
    if timing.rule == "per-pose-speed" and poses is not None:
        speeds = np.asarray(timing.pose_speeds_mm_s)[np.asarray(poses)]
        return Timing.per_pose_speed(speeds.tolist(), air_speed_mm_s=timing.air_speed_mm_s)
    if timing.rule != "per-stroke-speed" or timing.stroke_speeds_mm_s is None:
        return timing
    speeds = [timing.stroke_speeds_mm_s[int(k)] for k in strokes]
    return Timing.per_stroke_speed(speeds, air_speed_mm_s=timing.air_speed_mm_s)
