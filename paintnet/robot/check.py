"""Will a robot run it? Every pose of a program checked on a robot model.

:func:`check_program` places the robot (given base pose or ``"auto"``), solves the inverse
kinematics along each stroke with continuity (each pose seeded from its neighbour; a stroke whose
solution jumps, leaves the joint limits or fails is retried from other start configurations, i.e.
other rolls and arm configurations), then checks every pose:

==============  ==========================================================================
status          meaning (first failed check, in this order)
==============  ==========================================================================
``unreachable``  no joint solution within tolerance (too far, too close, or no convergence)
``joint_limit``  no solution inside the joint ranges: the solver stopped with a joint at a limit
``collision``    the gun body or an arm link touches the part (needs the mesh)
``wrist_flip``   a joint jumps by more than ``flip_deg`` from the previous pose of the stroke
``speed_limit``  a joint would move faster than its limit at the program's timing
``singular``     the arm's Jacobian is within ``singular_margin`` of a singularity
``ok``           every check passed
==============  ==========================================================================

A pose is *reachable* when its status is neither ``unreachable`` nor ``joint_limit``.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from paintnet.config_keys import config_from_dict, config_to_dict
from paintnet.conventions import STANDOFF_MM
from paintnet.errors import InputError
from paintnet.program import Program, Timing
from paintnet.robot.ik import seeds, solve_ik
from paintnet.robot.model import DEFAULT_ROBOT, Gun, RobotModel, load_robot

log = logging.getLogger(__name__)

STATUSES: tuple[str, ...] = (
    "ok", "unreachable", "joint_limit", "collision", "wrist_flip", "speed_limit", "singular",
)  # fmt: skip


@dataclass(frozen=True)
class ReachConfig:
    """Tolerances and gun geometry of a reach check (saved in ``reach.json``)."""

    standoff_mm: float = STANDOFF_MM
    gun_length_mm: float = 300.0
    gun_radius_mm: float = 40.0
    position_tol_mm: float = 0.05
    axis_tol_deg: float = 0.05
    flip_deg: float = 30.0
    singular_margin: float = 0.01
    collision_spacing_mm: float = 15.0
    stroke_tries: int = 3
    placement_poses: int = 150

    def to_dict(self) -> dict[str, Any]:
        return config_to_dict(self)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> ReachConfig:
        return config_from_dict(cls, d, "reach config")


@dataclass(frozen=True)
class BasePose:
    """Robot base in the part frame: position (mm) and yaw about +z (degrees, file boundary)."""

    x_mm: float = 0.0
    y_mm: float = 0.0
    z_mm: float = 0.0
    yaw_deg: float = 0.0

    @classmethod
    def parse(cls, text: str) -> BasePose:
        """``"x,y,z,yaw_deg"`` (mm, degrees)."""
        try:
            vals = [float(v) for v in text.split(",")]
        except ValueError as e:
            raise InputError(f"--base must be 'auto' or x,y,z,yaw_deg, got {text!r}") from e
        if len(vals) != 4 or not all(math.isfinite(v) for v in vals):
            raise InputError(f"--base must be 'auto' or x,y,z,yaw_deg, got {text!r}")
        return cls(*vals)

    def rotation(self) -> np.ndarray:
        c, s = math.cos(math.radians(self.yaw_deg)), math.sin(math.radians(self.yaw_deg))
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def translation(self) -> np.ndarray:
        return np.array([self.x_mm, self.y_mm, self.z_mm])

    def to_base(self, points: np.ndarray) -> np.ndarray:
        """Part-frame points/vectors ``(N, 3)`` into the base frame (vectors: pass ``vector``)."""
        return (np.asarray(points, float) - self.translation()) @ self.rotation()

    def to_part(self, points: np.ndarray) -> np.ndarray:
        return np.asarray(points, float) @ self.rotation().T + self.translation()


@dataclass(frozen=True, eq=False)
class ReachReport:
    """Result of :func:`check_program`; ``to_dict()`` is the ``reach.json`` document.

    ``status`` ``(N,)`` one of :data:`STATUSES` per pose; ``joints`` ``(N, nq)`` radians (the
    track, when present, first and in mm), NaN where no solution was found; ``tcp_error_mm``
    and ``axis_error_deg`` ``(N,)`` the IK residuals; ``margin`` ``(N,)`` the singularity margin.
    ``bases`` holds every station's base pose (``base`` is the first) and ``stroke_station``
    ``(S,)`` the station each stroke runs from; joints are those of that station's robot.
    """

    robot: str
    joint_names: tuple[str, ...]
    base: BasePose
    track_mm: float | None
    status: np.ndarray
    joints: np.ndarray
    tcp_error_mm: np.ndarray
    axis_error_deg: np.ndarray
    margin: np.ndarray
    cycle_time_s: float
    program_cycle_time_s: float
    spray_time_s: float
    air_time_s: float
    timing: Timing
    config: ReachConfig
    placement_score: float | None = None
    notes: tuple[str, ...] = field(default_factory=tuple)
    bases: tuple[BasePose, ...] = ()
    stroke_station: np.ndarray | None = None

    @property
    def num_poses(self) -> int:
        return len(self.status)

    @property
    def reachable(self) -> np.ndarray:
        return ~np.isin(self.status, ["unreachable", "joint_limit"])

    def count(self, status: str) -> int:
        return int(np.sum(self.status == status))

    @property
    def reachable_percent(self) -> float:
        return 100.0 * float(self.reachable.mean()) if self.num_poses else 0.0

    @property
    def ok_percent(self) -> float:
        return 100.0 * float(np.mean(self.status == "ok")) if self.num_poses else 0.0

    @property
    def reachable_without_collision_percent(self) -> float:
        good = self.reachable & (self.status != "collision")
        return 100.0 * float(good.mean()) if self.num_poses else 0.0

    def summary(self) -> str:
        counts = ", ".join(f"{s} {self.count(s)}" for s in STATUSES if self.count(s))
        return (
            f"{self.robot}: {self.reachable_percent:.1f} % reachable, {self.ok_percent:.1f} % "
            f"pass every check ({counts}); cycle {self.cycle_time_s:.1f} s"
        )

    def to_dict(self, per_pose: bool = True) -> dict[str, Any]:
        is_track = self.track_mm is not None
        d: dict[str, Any] = {
            "format": "paintnet-reach",
            "version": 1,
            "robot": self.robot,
            "joint_names": list(self.joint_names),
            "units": {"joints": "deg (track: mm)", "time": "s", "position": "mm"},
            "base": asdict(self.base),
            "stations": [asdict(b) for b in (self.bases or (self.base,))],
            "stroke_station": None
            if self.stroke_station is None
            else [int(v) for v in self.stroke_station],
            "track_mm": self.track_mm,
            "num_poses": self.num_poses,
            "reachable_percent": round(self.reachable_percent, 3),
            "ok_percent": round(self.ok_percent, 3),
            "reachable_without_collision_percent": round(
                self.reachable_without_collision_percent, 3
            ),
            "status_counts": {s: self.count(s) for s in STATUSES},
            "unreachable_poses": self.count("unreachable"),
            "joint_limit_poses": self.count("joint_limit"),
            "collision_poses": self.count("collision"),
            "wrist_flip_poses": self.count("wrist_flip"),
            "speed_limited_poses": self.count("speed_limit"),
            "singular_poses": self.count("singular"),
            "cycle_time_s": round(self.cycle_time_s, 4),
            "program_cycle_time_s": round(self.program_cycle_time_s, 4),
            "spray_time_s": round(self.spray_time_s, 4),
            "air_time_s": round(self.air_time_s, 4),
            "placement_score": self.placement_score,
            "notes": list(self.notes),
            "config": self.config.to_dict(),
            "timing": self.timing.to_dict(),
        }
        if per_pose:
            deg = joints_for_file(self.joints, is_track)
            d["poses"] = [
                {
                    "index": i,
                    "status": str(s),
                    "joints": None if not np.all(np.isfinite(q)) else [round(v, 4) for v in q],
                }
                for i, (s, q) in enumerate(zip(self.status, deg.tolist()))
            ]
        return d


def joints_for_file(joints: np.ndarray, has_track: bool) -> np.ndarray:
    """Joint values at the file boundary: degrees, the track in mm."""
    out = np.rad2deg(np.asarray(joints, float))
    if has_track and out.size:
        out[:, 0] = joints[:, 0]
    return out


# --- checks ---------------------------------------------------------------------------------


def check_scale(program: Program, mesh: Any = None, reach_mm: float | None = None) -> None:
    """Refuse a program whose size is implausible in mm (e.g. written in metres)."""
    if program.num_poses < 2:
        return
    ext = float(np.ptp(program.poses[:, :3], axis=0).max())
    if mesh is not None:
        part = float(np.ptp(np.asarray(mesh.vertices), axis=0).max())
        if part > 0 and ext < part / 50.0:
            raise InputError(
                f"the program spans {ext:.3g} mm but the part {part:.0f} mm: is the program "
                "in metres? paintnet programs are in millimetres"
            )
    elif ext < 10.0 and float(np.abs(program.poses[:, :3]).max()) < 10.0:
        raise InputError(
            f"the program spans only {ext:.3g} mm: is it in metres? paintnet programs are in mm"
        )
    if reach_mm is not None and ext > 100.0 * reach_mm:
        raise InputError(
            f"the program spans {ext:.3g} mm, 100 times the robot's reach: wrong unit?"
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
) -> list[np.ndarray]:
    """Distinct solutions of a stroke's first pose from every start, best limit margin first.

    This is the roll (and arm configuration) search: each start converges to another point of
    the pose's one-parameter family of solutions."""
    found: list[tuple[float, np.ndarray]] = []
    for q0 in starts:
        r = solve_ik(
            robot, nozzle, axis, q0, max_iter=100, position_tol_mm=cfg.position_tol_mm,
            axis_tol_rad=math.radians(cfg.axis_tol_deg),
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
) -> _Solution:
    """IK along one stroke, continuing each pose from its neighbour, from the best start
    configurations of its first reachable pose; the run with the fewest failed poses wins."""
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
    cands = _start_candidates(robot, nozzle[first], axis[first], starts, cfg)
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
                position_tol_mm=cfg.position_tol_mm, axis_tol_rad=tol_ax,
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
    keep = length > 1e-6
    from paintnet.robot.collide import capsule_spheres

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


def solve_program(
    robot: RobotModel, program: Program, base: BasePose, cfg: ReachConfig
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Joint solutions ``(N, nq)``, converged ``(N,)``, IK residuals (mm, rad) and
    stopped-at-a-limit ``(N,)`` for one base."""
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


def _joint_seconds(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """``(N - 1,)`` seconds the slowest joint needs from pose i to i + 1 at its speed limit."""
    if len(q) < 2:
        return np.zeros(0)
    dq = np.nan_to_num(np.abs(np.diff(q, axis=0)), nan=0.0)
    return (dq / np.maximum(robot.max_speed[None, :], 1e-12)).max(axis=1)


def cycle_times(
    robot: RobotModel,
    program: Program,
    q: np.ndarray,
    station: np.ndarray,
    timing: Timing,
    standoff_mm: float,
) -> tuple[float, float]:
    """(spray, air) seconds as the robot would run them.

    Each in-stroke interval takes the longer of its programmed time and the time the joints
    need at their speed limits; each air move the longer of the straight nozzle move at the
    air speed and the joint move (a move between stations: the nozzle move only).
    """
    if program.num_poses < 2:
        return 0.0, 0.0
    same = program.stroke_index[1:] == program.stroke_index[:-1]
    need = _joint_seconds(robot, q)
    spray = float(np.sum(np.maximum(timing.interval_durations_s(program), need)[same]))
    air_cart = timing.air_moves_mm(program, standoff_mm) / timing.air_speed_mm_s
    switch = (station[1:] != station[:-1])[~same]
    air = float(np.sum(np.where(switch, air_cart, np.maximum(air_cart, need[~same]))))
    return spray, air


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
    q, conv, pe, ae, limited = solve_program(robot, program, base, cfg)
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
    need_t = _joint_seconds(robot, q)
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


def check_program(
    program: Program,
    mesh: Any = None,
    timing: Timing | None = None,
    robot: str | Path | RobotModel = DEFAULT_ROBOT,
    base: str | BasePose | tuple[float, float, float, float] | list[BasePose] = "auto",
    track_mm: float | None = None,
    config: ReachConfig | None = None,
    stations: int = 1,
) -> ReachReport:
    """Check every pose of ``program`` (mm, part frame) on a robot; see the module docstring.

    ``mesh``: the part (trimesh, mm) for collisions and placement (None: no collision check);
    ``timing``: the program's :class:`~paintnet.program.Timing` (None: constant speed);
    ``robot``: a built-in name (:func:`paintnet.robot.model.builtin_robots`), a DH table
    ``.json`` or a ``.urdf`` file, or a loaded :class:`RobotModel`; ``base``: ``"auto"``
    (search the placement reaching most poses), ``"x,y,z,yaw_deg"`` or a :class:`BasePose`;
    ``track_mm``: length of a linear track under the robot (None: fixed base; ignored for a
    loaded :class:`RobotModel`, which carries its own);
    ``stations``: with ``base="auto"``, up to this many base poses (robots on several sides of
    the part, or turntable positions), each stroke run from the station that runs it best —
    programs painting a part all round need more than one.
    """
    cfg = config or ReachConfig()
    timing = timing or Timing.constant_speed()
    if program.num_poses == 0:
        raise InputError("the program has no poses to check")
    if int(stations) < 1:
        raise InputError(f"stations must be at least 1, got {stations}")
    if isinstance(robot, RobotModel):
        model = robot
    else:
        gun = Gun(cfg.gun_length_mm, cfg.gun_radius_mm)
        model = load_robot(robot, gun=gun, track_mm=track_mm)
    reach = robot_reach_mm(model)
    check_scale(program, mesh, reach)
    collider = None
    if mesh is not None:
        from paintnet.robot.collide import PartCollider

        collider = PartCollider(mesh, cfg.collision_spacing_mm)
    notes: list[str] = []
    score = None
    assign = np.zeros(program.num_strokes, dtype=np.int64)
    if isinstance(base, str) and base.strip().lower() == "auto":
        from paintnet.robot.placement import auto_stations

        bases, assign, score = auto_stations(
            model, program, mesh, timing, collider, cfg, int(stations)
        )
    elif isinstance(base, str):
        bases = [BasePose.parse(base)]
    elif isinstance(base, BasePose):
        bases = [base]
    elif isinstance(base, list):
        bases = list(base)
    else:
        bases = [BasePose(*[float(v) for v in base])]
    if len(bases) > 1 and not isinstance(base, str):
        raise InputError("several given bases need a station per stroke: use base='auto'")
    n = program.num_poses
    status = np.full(n, "ok", dtype=object)
    q = np.full((n, model.nq), np.nan)
    pe, ae, margin = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
    for k, b in enumerate(bases):
        strokes = np.flatnonzero(assign == k)
        if not len(strokes):
            continue
        mask = np.isin(program.stroke_index, strokes)
        sub = Program.from_strokes(
            [s for j, s in enumerate(program.strokes()) if j in set(strokes.tolist())]
        )
        sub_timing = _sub_timing(timing, strokes)
        st, qq, ex = evaluate(model, sub, b, sub_timing, collider, cfg)
        status[mask], q[mask] = st, qq
        pe[mask], ae[mask], margin[mask] = ex["tcp_error_mm"], ex["axis_error_deg"], ex["margin"]
    pose_station = assign[program.stroke_index]
    spray, air = cycle_times(model, program, q, pose_station, timing, cfg.standoff_mm)
    if collider is None:
        notes.append("no part mesh: collisions not checked")
    report = ReachReport(
        robot=model.name,
        joint_names=tuple(model.joint_names),
        base=bases[0],
        track_mm=model.track_mm,
        status=status.astype(str),
        joints=q,
        tcp_error_mm=pe,
        axis_error_deg=ae,
        margin=margin,
        cycle_time_s=spray + air,
        program_cycle_time_s=timing.cycle_time_s(program, cfg.standoff_mm),
        spray_time_s=spray,
        air_time_s=air,
        timing=timing,
        config=cfg,
        placement_score=score,
        notes=tuple(notes),
        bases=tuple(bases),
        stroke_station=assign,
    )
    log.info("%s", report.summary())
    return report


def _sub_timing(timing: Timing, strokes: np.ndarray) -> Timing:
    """The timing of a subset of strokes (per-stroke speeds follow their strokes)."""
    if timing.rule != "per-stroke-speed" or timing.stroke_speeds_mm_s is None:
        return timing
    speeds = [timing.stroke_speeds_mm_s[int(k)] for k in strokes]
    return Timing.per_stroke_speed(speeds, air_speed_mm_s=timing.air_speed_mm_s)
