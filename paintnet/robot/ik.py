"""Inverse kinematics for a spray gun: nozzle position and spray axis, the roll left free.

A pose fixes 5 of the 6 tool degrees of freedom (the gun is symmetric about its axis), so the
solver is damped least squares on a 5-row task: the nozzle position (mm) and the tool axis,
with the rotation about the axis projected out. Its minimum-norm steps move the joints as
little as possible, so seeding each pose from its neighbour's solution follows the stroke
continuously and lets the roll drift only as far as the arm needs; a small null-space pull
towards the middle of the joint ranges spends the free roll on staying inside the limits.
FK, Jacobians: Pinocchio (:class:`paintnet.robot.model.RobotModel`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from paintnet.robot.model import RobotModel

AXIS_WEIGHT_MM = 500.0
"""Millimetres of nozzle error that weigh as much as one radian of axis error."""


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """3-vector cross product (np.cross costs ~20× more on single vectors)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


_EYE3, _EYE6 = np.eye(3), np.eye(6)


@dataclass(frozen=True)
class IKResult:
    q: np.ndarray
    converged: bool
    position_error_mm: float
    axis_error_rad: float
    iterations: int

    def at_limit(self, robot: RobotModel) -> bool:
        """Some joint sits at its range end (an unconverged solve stopped by a limit)."""
        tol = 1e-6 * np.maximum(robot.upper - robot.lower, 1.0)
        return bool(np.any((self.q <= robot.lower + tol) | (self.q >= robot.upper - tol)))


def solve_ik(
    robot: RobotModel,
    nozzle_mm: np.ndarray,
    axis: np.ndarray,
    q0: np.ndarray,
    max_iter: int = 40,
    position_tol_mm: float = 0.05,
    axis_tol_rad: float = 1e-3,
    damping: float = 1.0,
    limit_gain: float = 0.05,
    roll_ref: np.ndarray | None = None,
    roll_tol_rad: float = 0.05,
) -> IKResult:
    """Joints putting the nozzle at ``nozzle_mm`` with the tool z axis (the spray axis) along
    ``axis``.

    Both are in the robot's base frame. ``damping`` (mm) keeps steps bounded near
    singularities; ``limit_gain`` scales the null-space pull towards the joint-range middles.
    ``roll_ref`` (a unit vector ⟂ ``axis``): where the tool x axis should point — the roll,
    pursued in the null space of the 5-row task, so it never costs position or axis accuracy;
    a roll a joint limit blocks is given up (the solve converges at the nearest roll it gets).
    """
    q = np.clip(np.array(q0, dtype=float), robot.lower, robot.upper)
    mid = 0.5 * (robot.lower + robot.upper)
    span = np.maximum(robot.upper - robot.lower, 1e-6)
    metric = np.ones(robot.nq)
    if robot.track_mm is not None:
        metric[0] = 1e-3  # a metre of track weighs like a radian of joint
    pos_err = ax_err = np.inf
    lower, upper, inv_metric = robot.lower, robot.upper, 1.0 / metric
    a = np.empty((6, robot.nq))
    rhs = np.empty((6, 2))
    reg = damping**2 * _EYE6
    best, stale = np.inf, 0
    roll_best, roll_stale = np.inf, 0
    for it in range(max_iter + 1):
        p, rot, jac = robot.tcp_pose_and_jacobian(q)
        z = rot[:, 2]
        e_p = nozzle_mm - p
        e_r = _cross(z, axis)
        pos_err = math.sqrt(float(e_p @ e_p))
        ax_err = math.atan2(math.sqrt(float(e_r @ e_r)), float(z @ axis))
        placed = pos_err <= position_tol_mm and ax_err <= axis_tol_rad
        e_roll = 0.0
        if roll_ref is not None:
            x = rot[:, 0]
            e_roll = math.atan2(float(_cross(x, roll_ref) @ z), float(x @ roll_ref))
        if placed:
            if roll_ref is None or abs(e_roll) <= roll_tol_rad:
                return IKResult(q, True, pos_err, ax_err, it)
            # Turning the roll: stop where it no longer gets closer (a limit blocks it).
            if abs(e_roll) < 0.9 * roll_best:
                roll_best, roll_stale = abs(e_roll), 0
            else:
                roll_stale += 1
            if roll_stale >= 3 or it == max_iter:
                return IKResult(q, True, pos_err, ax_err, it)
        if it == max_iter:
            break
        # Stagnation (typically a joint pinned at its limit): give up early.
        err = pos_err + AXIS_WEIGHT_MM * ax_err
        if not placed:
            if err < 0.98 * best:
                best, stale = err, 0
            else:
                stale += 1
                if stale >= 6:
                    break
        if z @ axis < 0:  # pointing away: rotate about any axis perpendicular to z
            e_r = _cross(z, axis + 0.5 * _cross(z, np.array([1.0, 0.0, 0.0])) + 1e-3)
        # Unknowns u = q · metric (track in metres), so a metre of track costs like a radian;
        # axis rows: the angular Jacobian with the rotation about z (the free roll) removed.
        jw = jac[3:]
        a[:3] = jac[:3]
        a[3:] = AXIS_WEIGHT_MM * (jw - np.outer(z, z @ jw))
        a *= inv_metric
        # Null-space pull towards the range middles: spends the free roll (and the track).
        pull = limit_gain * (mid - q) / (0.5 * span)
        rhs[:3, 0] = e_p
        rhs[3:, 0] = AXIS_WEIGHT_MM * e_r
        rhs[:, 1] = a @ pull
        if roll_ref is None:
            sol = np.linalg.solve(a @ a.T + reg, rhs)
            du = a.T @ (sol[:, 0] - sol[:, 1]) + pull
        else:
            # The roll as a second-priority task: the joint direction turning the tool about
            # z, projected into the null space of the position and axis rows, scaled to
            # turn by e_roll (to first order), so the nozzle and the axis stay put.
            jz = (z @ jw) * inv_metric
            sol = np.linalg.solve(a @ a.T + reg, np.column_stack([rhs, a @ jz]))
            n_roll = jz - a.T @ sol[:, 2]
            gain = e_roll / max(float(jz @ n_roll), 1e-9)
            du = a.T @ (sol[:, 0] - sol[:, 1]) + pull + gain * n_roll
        biggest = float(np.abs(du).max())
        if biggest > 0.3:  # large steps leave the linear model
            du *= 0.3 / biggest
        # Projected step: the joints never leave their ranges, so a pose the arm can only
        # reach past a limit ends unconverged with that joint at its limit.
        q = np.minimum(np.maximum(q + du * inv_metric, lower), upper)
    return IKResult(q, False, pos_err, ax_err, max_iter)


def seeds(robot: RobotModel, nozzle_mm: np.ndarray, count: int = 12) -> list[np.ndarray]:
    """Starting configurations for a pose with no neighbour: first joint turned towards it,
    then deterministic random configurations inside the limits."""
    rng = np.random.default_rng(12345)
    arm0 = 1 if robot.track_mm is not None else 0
    mid = 0.5 * (robot.lower + robot.upper)
    out = []
    toward = float(np.arctan2(nozzle_mm[1], nozzle_mm[0]))
    base = np.clip(np.zeros(robot.nq), robot.lower, robot.upper)
    if robot.track_mm is not None:
        base[0] = np.clip(nozzle_mm[1], 0.0, robot.track_mm)
        toward = 0.0
    for wrist in ((0.0, 0.6, 0.0), (0.0, -0.6, 0.0), (1.5, 0.6, -1.5), (-1.5, 0.6, 1.5)):
        q = base.copy()
        q[arm0] = np.clip(toward, robot.lower[arm0], robot.upper[arm0])
        if robot.nq - arm0 >= 6:
            q[arm0 + 3 : arm0 + 6] = wrist
        out.append(np.clip(q, robot.lower, robot.upper))
    while len(out) < count:
        q = rng.uniform(robot.lower, robot.upper)
        q = 0.5 * (q + mid)
        q[arm0] = toward + rng.uniform(-0.5, 0.5)
        if robot.track_mm is not None:
            q[0] = base[0]
        out.append(np.clip(q, robot.lower, robot.upper))
    return out[:count]
