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
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from paintnet.errors import InputError
from paintnet.program import Program, Timing
from paintnet.robot.cell import STATUSES, BasePose, ReachConfig
from paintnet.robot.collide import PartCollider
from paintnet.robot.model import DEFAULT_ROBOT, Gun, RobotModel, load_robot
from paintnet.robot.placement import auto_stations
from paintnet.robot.solve import evaluate, joint_seconds, robot_reach_mm, sub_timing

__all__ = [
    "STATUSES", "BasePose", "ReachConfig", "ReachReport", "check_program", "check_scale",
    "cycle_times", "joints_for_file",
]  # fmt: skip

log = logging.getLogger(__name__)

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
    need = joint_seconds(robot, q)
    spray = float(np.sum(np.maximum(timing.interval_durations_s(program), need)[same]))
    air_cart = timing.air_moves_mm(program, standoff_mm) / timing.air_speed_mm_s
    switch = (station[1:] != station[:-1])[~same]
    air = float(np.sum(np.where(switch, air_cart, np.maximum(air_cart, need[~same]))))
    return spray, air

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
        collider = PartCollider(mesh, cfg.collision_spacing_mm)
    notes: list[str] = []
    score = None
    assign = np.zeros(program.num_strokes, dtype=np.int64)
    if isinstance(base, str) and base.strip().lower() == "auto":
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
        st_timing = sub_timing(timing, strokes)
        st, qq, ex = evaluate(model, sub, b, st_timing, collider, cfg)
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
