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
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from paintnet.errors import InputError
from paintnet.program import Program, Timing
from paintnet.robot.cell import POSITIONERS, STATUSES, BasePose, Hanger, ReachConfig, Station
from paintnet.robot.collide import PartCollider
from paintnet.robot.model import DEFAULT_ROBOT, Gun, RobotModel, load_robot
from paintnet.robot.placement import (
    FILL_ROUNDS,
    assign_runs,
    auto_hanger,
    auto_stations,
    change_seconds,
    repair_states,
)
from paintnet.robot.runs import face_runs, pieces, run_program, run_stroke
from paintnet.robot.solve import evaluate, joint_seconds, robot_reach_mm, sub_timing

__all__ = [
    "STATUSES", "BasePose", "ReachConfig", "ReachReport", "check_program", "check_scale",
    "cycle_times", "joints_for_file", "joints_from_file", "read_reach",
]  # fmt: skip

log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class ReachReport:
    """Result of :func:`check_program`; ``to_dict()`` is the ``reach.json`` document.

    ``status`` ``(N,)`` one of :data:`STATUSES` per pose; ``joints`` ``(N, nq)`` radians (the
    track, when present, first and in mm), NaN where no solution was found; ``tcp_error_mm``
    and ``axis_error_deg`` ``(N,)`` the IK residuals; ``margin`` ``(N,)`` the singularity margin.
    ``bases`` holds every station's base pose in the part frame (``base`` is the first),
    ``stations`` the stations themselves (robot, its base in the cell frame, positioner angle),
    ``pose_station`` ``(N,)`` the station each pose runs from and ``stroke_station`` ``(S,)``
    the one running most of each stroke; ``piece_index`` ``(N,)`` the stroke as executed (a
    stroke cut where it changes station); ``positioner`` the hanger, if any. Joints are those
    of the pose's station's robot.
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
    stations: tuple[Station, ...] = ()
    pose_station: np.ndarray | None = None
    piece_index: np.ndarray | None = None
    positioner: Hanger | None = None
    robot_source: str | None = None
    """What the robot model was built from (:attr:`RobotModel.source`): a built-in name or the
    DH table's / URDF's absolute path; None when unknown."""

    def station_of_pose(self) -> np.ndarray:
        """``(N,)`` the station each pose runs from."""
        if self.pose_station is not None:
            return self.pose_station
        return np.zeros(self.num_poses, dtype=np.int64)

    def positioner_deg(self) -> np.ndarray:
        """``(N,)`` the positioner angle at each pose (degrees; NaN without a positioner)."""
        angles = np.array(
            [np.nan if st.positioner_deg is None else st.positioner_deg for st in self.stations]
            or [np.nan]
        )
        return angles[self.station_of_pose()]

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
            "robot_source": self.robot_source,
            "joint_names": list(self.joint_names),
            "units": {"joints": "deg (track: mm)", "time": "s", "position": "mm"},
            "base": asdict(self.base),
            "stations": [st.to_dict() for st in self.stations]
            or [asdict(b) for b in (self.bases or (self.base,))],
            "positioner": None
            if self.positioner is None
            else {"kind": "hanger", **asdict(self.positioner)},
            "pieces": self.pieces(),
            "added_air_moves": max(0, len(self.pieces()) - self.num_strokes_in()),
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
            station = self.station_of_pose().tolist()
            angle = self.positioner_deg().tolist()
            d["poses"] = [
                {
                    "index": i,
                    "status": str(s),
                    "joints": None if not np.all(np.isfinite(q)) else [round(v, 4) for v in q],
                    "station": station[i],
                    "positioner_deg": None if not np.isfinite(angle[i]) else angle[i],
                }
                for i, (s, q) in enumerate(zip(self.status, deg.tolist()))
            ]
        return d

    @classmethod
    def from_dict(cls, d: Any, source: str | Path | None = None) -> ReachReport:
        """Inverse of :meth:`to_dict` (``per_pose=True``) for what the file holds: statuses,
        joints (back to radians; the track in mm), each pose's station, the pieces, the
        stations or bases, the positioner, the config, the timing and the totals. The IK
        residuals and the singularity margins are not in the file: NaN. Anything else is an
        :class:`~paintnet.errors.InputError` naming ``source`` (the file)."""
        if not isinstance(d, dict) or d.get("format") != "paintnet-reach":
            got = d.get("format") if isinstance(d, dict) else type(d).__name__
            raise InputError(f"not a paintnet reach.json (format {got!r})", source)
        if d.get("poses") is None:
            raise InputError(
                "written without per-pose data (a summary, e.g. plan.json's reach): give the "
                "reach.json of paintnet reach --out DIR",
                source,
            )
        try:
            return _report_from_dict(d)
        except InputError as e:
            raise InputError(e.message, source) from None
        except (KeyError, TypeError, ValueError, IndexError) as e:
            what = f"missing key {e}" if isinstance(e, KeyError) else str(e)
            raise InputError(f"malformed reach.json: {what}", source) from None

    def num_strokes_in(self) -> int:
        """Strokes of the checked program (before any cut at a station change)."""
        return 0 if self.stroke_station is None else len(self.stroke_station)

    def pieces(self) -> list[list[int]]:
        """``[first_pose, last_pose, station]`` of every stroke as executed, in order."""
        if self.piece_index is None or not self.num_poses:
            return []
        p = self.piece_index
        starts = np.flatnonzero(np.r_[True, p[1:] != p[:-1]])
        ends = np.r_[starts[1:] - 1, len(p) - 1]
        st = self.station_of_pose()
        return [[int(a), int(b), int(st[a])] for a, b in zip(starts, ends)]


def joints_for_file(joints: np.ndarray, has_track: bool) -> np.ndarray:
    """Joint values at the file boundary: degrees, the track in mm."""
    out = np.rad2deg(np.asarray(joints, float))
    if has_track and out.size:
        out[:, 0] = joints[:, 0]
    return out


def joints_from_file(values: np.ndarray, has_track: bool) -> np.ndarray:
    """Inverse of :func:`joints_for_file`: radians, the track (first) in mm."""
    out = np.deg2rad(np.asarray(values, float))
    if has_track and out.size:
        out[:, 0] = np.asarray(values, float)[:, 0]
    return out


def _station_from_dict(s: dict[str, Any]) -> Station:
    keys = ("x_mm", "y_mm", "z_mm", "yaw_deg")
    base = BasePose(*[float(s[k]) for k in keys])
    rb = s.get("robot_base")
    robot_base = None if rb is None else BasePose(*[float(rb[k]) for k in keys])
    angle, lift = s.get("positioner_deg"), s.get("lift_mm")
    if angle is None and robot_base == base:  # to_dict writes the base for robot_base None
        robot_base = None
    return Station(
        base,
        int(s["robot"]),
        robot_base,
        None if angle is None else float(angle),
        None if lift is None else float(lift),
    )


def _report_from_dict(d: dict[str, Any]) -> ReachReport:
    """:meth:`ReachReport.from_dict` of a document with per-pose data (errors: plain)."""
    n = int(d["num_poses"])
    poses = d["poses"]
    if not isinstance(poses, list) or len(poses) != n:
        raise InputError(f"num_poses is {n} but {len(poses)} per-pose entries follow")
    names = tuple(str(v) for v in d["joint_names"])
    track = d.get("track_mm")
    status = np.array([str(p["status"]) for p in poses], dtype="<U16")
    bad = sorted(set(status.tolist()) - set(STATUSES))
    if bad:
        raise InputError(f"unknown pose status {bad[0]!r}")
    raw = np.full((n, len(names)), np.nan)
    for i, p in enumerate(poses):
        if p["joints"] is not None:
            if len(p["joints"]) != len(names):
                raise InputError(f"pose {i}: {len(p['joints'])} joints, {len(names)} named")
            raw[i] = [float(v) for v in p["joints"]]
    joints = joints_from_file(raw, track is not None)
    station = np.array([int(p["station"]) for p in poses], dtype=np.int64)
    entries = d["stations"]
    if entries and all("robot" in s for s in entries):
        stations = tuple(_station_from_dict(s) for s in entries)
        bases = tuple(st.base for st in stations)
    else:
        stations = ()
        bases = tuple(BasePose(**{k: float(v) for k, v in b.items()}) for b in entries)
    if n and not (station.min() >= 0 and station.max() < max(len(bases), 1)):
        raise InputError(f"a pose's station is outside the {len(bases)} station(s)")
    piece = np.zeros(n, dtype=np.int64)
    end = -1
    for k, (first, last, _) in enumerate(d["pieces"]):
        if int(first) != end + 1 or int(last) < int(first):
            raise InputError(f"piece {k} [{first}, {last}] does not follow the one before")
        piece[int(first) : int(last) + 1] = k
        end = int(last)
    if d["pieces"] and end != n - 1:
        raise InputError(f"the pieces end at pose {end}, not at the last pose {n - 1}")
    pos = d.get("positioner")
    hanger = None
    if pos is not None:
        pos = dict(pos)
        if pos.pop("kind", None) != "hanger":
            raise InputError("positioner: only kind 'hanger' is known")
        hanger = Hanger(**{k: float(v) for k, v in pos.items()})
    stroke_station = d.get("stroke_station")
    nan = np.full(n, np.nan)
    return ReachReport(
        robot=str(d["robot"]),
        joint_names=names,
        base=BasePose(**{k: float(v) for k, v in d["base"].items()}),
        track_mm=None if track is None else float(track),
        status=status,
        joints=joints,
        tcp_error_mm=nan,
        axis_error_deg=nan.copy(),
        margin=nan.copy(),
        cycle_time_s=float(d["cycle_time_s"]),
        program_cycle_time_s=float(d["program_cycle_time_s"]),
        spray_time_s=float(d["spray_time_s"]),
        air_time_s=float(d["air_time_s"]),
        timing=Timing.from_dict(d["timing"]),
        config=ReachConfig.from_dict(d["config"]),
        placement_score=d.get("placement_score"),
        notes=tuple(str(v) for v in d.get("notes", ())),
        bases=bases,
        stroke_station=None if stroke_station is None else np.array(stroke_station, dtype=np.int64),
        stations=stations,
        pose_station=station,
        piece_index=piece if d["pieces"] else None,
        positioner=hanger,
        robot_source=d.get("robot_source"),
    )


def read_reach(path: str | Path) -> ReachReport:
    """``reach.json`` (as ``paintnet reach`` writes it) back as a :class:`ReachReport`
    (:meth:`ReachReport.from_dict`); a missing, unreadable or foreign file, or one without
    per-pose data, is a one-line :class:`~paintnet.errors.InputError` naming it."""
    import json

    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("no such reach.json", path) from None
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"cannot read it ({type(e).__name__})", path) from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise InputError(f"not JSON ({e.msg} at line {e.lineno})", path) from None
    return ReachReport.from_dict(doc, path)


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
    stations: tuple[Station, ...] = (),
    positioner_speed_deg_s: float = 60.0,
    lift_speed_mm_s: float = 250.0,
) -> tuple[float, float]:
    """(spray, air) seconds as the cell would run them.

    Each in-stroke interval takes the longer of its programmed time and the time the joints
    need at their speed limits; each air move the longer of the straight nozzle move at the
    air speed and the joint move; a move to another robot's station the nozzle move only, and
    one turning or lifting the positioner at least that move (``positioner_speed_deg_s``,
    ``lift_speed_mm_s``).
    """
    if program.num_poses < 2:
        return 0.0, 0.0
    same = program.stroke_index[1:] == program.stroke_index[:-1]
    need = joint_seconds(robot, q)
    spray = float(np.sum(np.maximum(timing.interval_durations_s(program), need)[same]))
    air_cart = timing.air_moves_mm(program, standoff_mm) / timing.air_speed_mm_s
    a, b = station[:-1][~same], station[1:][~same]
    robot_of = np.array([st.robot for st in stations] or [0])
    states = [(st.positioner_deg or 0.0, st.lift_mm or 0.0) for st in stations] or [(0.0, 0.0)]
    other_robot = robot_of[a] != robot_of[b]
    turn = change_seconds(states, positioner_speed_deg_s, lift_speed_mm_s)[a, b]
    same_robot = np.maximum(np.maximum(air_cart, need[~same]), turn)
    air = float(np.sum(np.where(other_robot, air_cart, same_robot)))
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
    *,
    positioner: str = "none",
    split_corners: bool | None = None,
) -> ReachReport:
    """Check every pose of ``program`` (mm, part frame) on a robot; see the module docstring.

    ``mesh``: the part (trimesh, mm) for collisions and placement (None: no collision check);
    ``timing``: the program's :class:`~paintnet.program.Timing` (None: constant speed);
    ``robot``: a built-in name (:func:`paintnet.robot.model.builtin_robots`), a DH table
    ``.json`` or a ``.urdf`` file, or a loaded :class:`RobotModel`; ``base``: ``"auto"``
    (search the placement reaching most poses), ``"x,y,z,yaw_deg"`` or a :class:`BasePose`;
    ``track_mm``: length of a linear track under the robot (None: fixed base; ignored for a
    loaded :class:`RobotModel`, which carries its own);
    ``stations``: with ``base="auto"``, up to this many stations — with ``positioner="none"``
    robots on several sides of the part, with ``positioner="hanger"`` one robot and this many
    equally spaced angles of a rotary hanger turning the part about the vertical axis through
    its centre (the part hangs, so its bottom is sprayed from below), each also hoisted or
    lowered where the program sprays up or down, plus the states the repair adds for runs
    those do not run (another lift or a small turn); programs painting a part all round need
    more than one. ``split_corners`` (default: when ``stations > 1``): cut
    strokes into face-runs where they turn a corner (:mod:`paintnet.robot.runs`), so each face
    of a wrapping stroke runs from the station facing it, with an air move between.
    """
    cfg = config or ReachConfig()
    timing = timing or Timing.constant_speed()
    if program.num_poses == 0:
        raise InputError("the program has no poses to check")
    if int(stations) < 1:
        raise InputError(f"stations must be at least 1, got {stations}")
    if positioner not in POSITIONERS:
        raise InputError(f"unknown positioner {positioner!r}: use one of {', '.join(POSITIONERS)}")
    if isinstance(robot, RobotModel):
        model = robot
        # The loaded model carries the gun it was built with: check that gun.
        cfg = replace(
            cfg, gun_length_mm=model.gun.length_mm, gun_angle_deg=model.gun.head_angle_deg
        )
    else:
        gun = Gun(cfg.gun_length_mm, cfg.gun_radius_mm, cfg.gun_angle_deg)
        model = load_robot(robot, gun=gun, track_mm=track_mm)
    reach = robot_reach_mm(model)
    check_scale(program, mesh, reach)
    collider = None
    if mesh is not None:
        collider = PartCollider(mesh, cfg.collision_spacing_mm)
    notes: list[str] = []
    score = None
    auto = isinstance(base, str) and base.strip().lower() == "auto"
    split = (int(stations) > 1) if split_corners is None else bool(split_corners)
    run = face_runs(program, cfg.corner_deg) if (auto and split) else program.stroke_index.copy()
    runs = run_program(program, run)
    r_stroke = run_stroke(program, run)
    hanger = None
    if auto and positioner == "hanger":
        pts = program.poses[:, :3] if mesh is None else np.asarray(mesh.vertices, float)
        centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
        hanger = Hanger(float(centre[0]), float(centre[1]), cfg.positioner_speed_deg_s)
        robot_base, states, share, score = auto_hanger(
            model, runs, mesh, sub_timing(timing, r_stroke), collider, cfg, int(stations), hanger,
            r_stroke,
        )  # fmt: skip
        cell = tuple(
            Station(hanger.station_base(robot_base, a, h), 0, robot_base, a, h) for a, h in states
        )
        change = change_seconds(states, hanger.speed_deg_s, hanger.lift_speed_mm_s)
        run_station = assign_runs(share, runs.stroke_lengths, r_stroke, change, cfg.switch_s)
    elif auto:
        bases, run_station, score = auto_stations(
            model, runs, mesh, sub_timing(timing, r_stroke), collider, cfg, int(stations)
        )
        cell = tuple(Station(b, k) for k, b in enumerate(bases))
    else:
        if isinstance(base, str):
            given = BasePose.parse(base)
        elif isinstance(base, BasePose):
            given = base
        elif isinstance(base, list):
            if len(base) != 1:
                raise InputError("several given bases need a station per stroke: use base='auto'")
            given = base[0]
        else:
            given = BasePose(*[float(v) for v in base])
        cell = (Station(given),)
        run_station = np.zeros(runs.num_strokes, dtype=np.int64)
    run_station = np.asarray(run_station, dtype=np.int64)
    ev = _Evaluation(
        model, program, timing, collider, cfg, cell, run, r_stroke, hanger,
        robot_base if hanger is not None else None,
    )  # fmt: skip
    res = ev.run(run_station, set())
    if auto and (len(cell) > 1 or hanger is not None):
        run_station, cut = ev.repair(run_station, res)
        res = ev.run(run_station, cut)
        if hanger is not None:
            run_station, res = ev.rejoin(run_station, res, cut)
        if len(ev.cell) > len(cell):
            notes.append(
                f"the repair added {len(ev.cell) - len(cell)} hanger state(s) for runs the "
                "first states did not run"
            )
        cell = ev.cell
    status, q, pe, ae, margin, piece = res
    executed = Program(program.poses, piece, np.arange(int(piece[-1]) + 1))
    pose_station = run_station[run]
    piece_stroke = np.zeros(executed.num_strokes, dtype=np.int64)
    piece_stroke[piece] = program.stroke_index
    spray, air = cycle_times(
        model, executed, q, pose_station, sub_timing(timing, piece_stroke), cfg.standoff_mm,
        cell, cfg.positioner_speed_deg_s,
    )  # fmt: skip
    if collider is None:
        notes.append("no part mesh: collisions not checked")
    votes = np.zeros((program.num_strokes, len(cell)))
    np.add.at(votes, (program.stroke_index, pose_station), 1.0)
    report = ReachReport(
        robot=model.name,
        joint_names=tuple(model.joint_names),
        base=cell[0].base,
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
        bases=tuple(st.base for st in cell),
        stroke_station=np.argmax(votes, axis=1).astype(np.int64),
        stations=cell,
        pose_station=pose_station,
        piece_index=piece,
        positioner=hanger,
        robot_source=model.source,
    )
    log.info("%s", report.summary())
    return report


GOOD_FINAL = ("ok", "speed_limit", "wrist_flip", "singular")
"""Statuses the station repair counts as run (reachable, no collision)."""


class _Evaluation:
    """The final check of a program on a cell: every station solves its pieces (runs of one
    stroke joined while they stay on that station), in program order. With a hanger
    (``hanger``, the robot at ``robot_base`` in the cell frame) the repair may add states."""

    def __init__(
        self, model, program, timing, collider, cfg, cell, run, r_stroke, hanger=None,
        robot_base=None,
    ) -> None:  # fmt: skip
        self.model, self.program, self.timing = model, program, timing
        self.collider, self.cfg, self.cell = collider, cfg, tuple(cell)
        self.run_of, self.r_stroke = run, r_stroke
        self.hanger, self.robot_base = hanger, robot_base

    def solve(self, k: int | Station, mask: np.ndarray, piece: np.ndarray):
        """Statuses, joints and extras of the poses ``mask`` from station ``k`` (an index into
        the cell, or a station not in it yet; strokes: their pieces)."""
        station = self.cell[k] if isinstance(k, (int, np.integer)) else k
        sub_piece = piece[mask]
        _, local = np.unique(sub_piece, return_inverse=True)
        sub = Program(self.program.poses[mask], local, np.arange(int(local.max()) + 1))
        strokes = np.zeros(sub.num_strokes, dtype=np.int64)
        strokes[local] = self.program.stroke_index[mask]
        st_timing = sub_timing(self.timing, strokes, np.flatnonzero(mask))
        return evaluate(self.model, sub, station.base, st_timing, self.collider, self.cfg)

    def run(self, run_station: np.ndarray, cut: set[int]):
        n = self.program.num_poses
        piece = pieces(self.program, self.run_of, run_station, cut)
        status = np.full(n, "ok", dtype=object)
        q = np.full((n, self.model.nq), np.nan)
        pe, ae, margin = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
        pose_station = run_station[self.run_of]
        for k in range(len(self.cell)):
            mask = pose_station == k
            if not mask.any():
                continue
            st, qq, ex = self.solve(k, mask, piece)
            status[mask], q[mask] = st, qq
            pe[mask], ae[mask] = ex["tcp_error_mm"], ex["axis_error_deg"]
            margin[mask] = ex["margin"]
        return status.astype(str), q, pe, ae, margin, piece

    def _candidates(self, k0: int, near: tuple[int, ...] = ()) -> list[int | Station]:
        """Where a run failing from station ``k0`` is retried, the likeliest first: the stations
        of the runs before and after it (``near``: kept, the run adds no hand-over), with a
        hanger the states :func:`~paintnet.robot.placement.repair_states` proposes (a moved
        hoist, a small turn; existing stations where they match), then every other station."""
        out: list[int | Station] = [k for k in dict.fromkeys(near) if k != k0]
        st0 = self.cell[k0]
        if self.hanger is not None and st0.positioner_deg is not None:
            index = {(st.positioner_deg, st.lift_mm): k for k, st in enumerate(self.cell)}
            for a, h in repair_states(st0.positioner_deg, st0.lift_mm or 0.0):
                k = index.get((a, h))
                base = self.hanger.station_base(self.robot_base, a, h)
                out.append(Station(base, 0, self.robot_base, a, h) if k is None else k)
        seen = {k for k in out if isinstance(k, int)} | {k0}
        out = list(dict.fromkeys(out))
        return out + [k for k in range(len(self.cell)) if k not in seen]

    def repair(self, run_station: np.ndarray, res) -> tuple[np.ndarray, set[int]]:
        """Every run with poses out of reach or colliding tried alone from other stations
        (and, with a hanger, from new states: :meth:`_candidates`) until one runs all of it
        (it moves where it runs most; a new state joins the cell); a run whose first pose
        flips the wrist at a corner inside a piece starts a new piece (an air move at the
        corner)."""
        status, piece = res[0], res[-1]
        good = np.isin(status, GOOD_FINAL)
        out = run_station.copy()
        one = np.zeros(self.program.num_poses, dtype=np.int64)
        for r in np.unique(self.run_of[~good]):
            mask = self.run_of == r
            here, n, pick = int(good[mask].sum()), int(mask.sum()), None
            near = tuple(int(out[j]) for j in (r - 1, r + 1) if 0 <= j < len(out))
            for k in self._candidates(int(run_station[r]), near):
                st, _, _ = self.solve(k, mask, one)
                there = int(np.isin(st, GOOD_FINAL).sum())
                if there > here:
                    pick, here = k, there
                if here == n:
                    break
            if isinstance(pick, Station):
                self.cell = (*self.cell, pick)
                pick = len(self.cell) - 1
            if pick is not None:
                out[r] = pick
        first = np.flatnonzero(np.r_[True, self.run_of[1:] != self.run_of[:-1]])
        inner = first[(first > 0) & (piece[first] == piece[np.maximum(first - 1, 0)])]
        cut = {int(self.run_of[i]) for i in inner if status[i] == "wrist_flip"}
        return out, cut

    def _change_s(self) -> np.ndarray:
        """``(K, K)`` the hanger's move time between the cell's states."""
        assert self.hanger is not None
        states = [(st.positioner_deg or 0.0, st.lift_mm or 0.0) for st in self.cell]
        return change_seconds(states, self.hanger.speed_deg_s, self.hanger.lift_speed_mm_s)

    def rejoin(self, run_station: np.ndarray, res, cut: set[int]):
        """``(run_station, res)`` after hand-overs the repair left are taken back where a
        neighbour's state runs a run as far as its own: the repair moves each failing run
        alone, so its neighbours stay on the state it left and the stroke is cut twice.

        Each round solves the runs beside a hand-over from the state across it (every run
        alone, at full resolution; :data:`~paintnet.robot.placement.FILL_ROUNDS` rounds)
        and re-assigns every run by :func:`~paintnet.robot.placement.assign_runs` over the
        poses each state was seen to run (the current check's for its own state). The new
        assignment is checked whole; it is kept only when it runs at least as many poses,
        after a repair of what it lost."""
        status = res[0]
        n_run = len(run_station)
        cols = np.arange(n_run)
        length = np.bincount(self.run_of, minlength=n_run).astype(float)
        good0 = np.isin(status, GOOD_FINAL)
        share = np.zeros((len(self.cell), n_run))
        share[run_station, cols] = np.bincount(self.run_of, good0, n_run) / length
        seen = np.zeros(share.shape, dtype=bool)
        seen[run_station, cols] = True
        change = self._change_s()
        assign = run_station
        for _ in range(FILL_ROUNDS):
            assign = assign_runs(share, length, self.r_stroke, change, self.cfg.switch_s)
            want = np.zeros_like(seen)
            r = cols[1:]
            want[assign[r - 1], r] = True
            want[assign[r], r - 1] = True
            want &= ~seen
            if not want.any():
                break
            for k in np.flatnonzero(want.any(axis=1)):
                mask = np.isin(self.run_of, np.flatnonzero(want[k]))
                st, _, _ = self.solve(int(k), mask, self.run_of)
                ok = np.bincount(self.run_of[mask], np.isin(st, GOOD_FINAL), n_run)
                share[k, want[k]] = ok[want[k]] / length[want[k]]
            seen |= want
        if np.array_equal(assign, run_station):
            return run_station, res
        new = self.run(assign, cut)
        lost = np.isin(new[0], GOOD_FINAL).sum() < good0.sum()
        if lost:
            assign, cut2 = self.repair(assign, new)
            new = self.run(assign, cut | cut2)
        if np.isin(new[0], GOOD_FINAL).sum() < good0.sum():
            log.debug("rejoin: %d poses fewer run, kept the repair's assignment", good0.sum())
            return run_station, res
        log.debug("rejoin: %d -> %d pieces", int(res[-1][-1]) + 1, int(new[-1][-1]) + 1)
        return assign, new
