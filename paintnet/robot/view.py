"""The robot arm of a cell check for the reports' 3-D view (:mod:`paintnet.viz.view3d`).

:func:`arm_block` turns a :class:`~paintnet.robot.check.ReachReport` and its
:class:`~paintnet.robot.model.RobotModel` into the page's ``robot`` block: for a set of the
program's poses (every pose up to :data:`MAX_SAMPLES`, else every piece's first and last pose
and evenly spaced ones between) the arm's link chain — the joint origins, the flange and the
nozzle (:meth:`RobotModel.origins_mm`, Pinocchio's forward kinematics) — from the pose's joint
solution, placed with the base of the pose's station.

Frame. The view draws the part fixed, in the part frame, so the arm is drawn there too: each
station's ``base`` is the robot base in the part frame (:meth:`paintnet.robot.cell.Hanger.
station_base`), so with the hanger, which turns the part in front of one robot, the robot
appears to move around the part from station to station. That is the same motion seen from the
part; the check itself (:func:`paintnet.robot.solve.evaluate`) places the links the same way.

Poses without a joint solution (NaN) have no arm (``drawn`` 0). The viewer places the arm at
the sample at or before the gun's pose and interpolates the chain's points linearly towards
the next sample of the same piece (both solved), so between two samples the drawn links are
close to, not exactly, the forward kinematics; at every sample they are exact (float32).

From a file. :func:`reach_view_arm` is ``paintnet view --reach``: it reads a ``paintnet
reach`` result back (:func:`paintnet.robot.check.read_reach`), rebuilds the robot model the
check used (:func:`reach_model`: the built-in name or robot file and the gun its
``reach.json`` records) and makes the same block, refusing in one line a file of another
program or a robot file that is gone or no longer the one checked.
"""

from __future__ import annotations

import base64
from pathlib import Path
from typing import Any

import numpy as np

from paintnet.errors import InputError
from paintnet.program import Program
from paintnet.robot.cell import STATUSES, BasePose
from paintnet.robot.check import ReachReport, read_reach
from paintnet.robot.model import Gun, RobotModel, builtin_robots, load_robot

MAX_SAMPLES = 2000
"""Arm samples in the page at most (~2000 × 8 points × 12 bytes: 260 kB of base64)."""
FAILED = ("unreachable", "joint_limit", "collision")
"""Statuses the viewer draws in red: the pose cannot be run."""
WARNED = ("wrist_flip", "singular")
"""Statuses drawn in amber: runs, but the arm flips its wrist or nears a singularity."""
MODEL_TOL_MM = 1.0
"""How far the rebuilt model may put a checked pose's nozzle from the program's (the check
solves to 0.05 mm; the file rounds joints to 1e-4 degrees)."""
HANGER_NOTE = (
    "robot drawn in the part's frame: the hanger turns the part, here the robot moves around it"
)


def _b64(a: np.ndarray, dtype: str) -> str:
    return base64.b64encode(np.ascontiguousarray(a, dtype=dtype).tobytes()).decode("ascii")


def sample_poses(piece: np.ndarray, max_samples: int = MAX_SAMPLES) -> np.ndarray:
    """Sorted pose indices to draw the arm at: all of them up to ``max_samples``, else each
    piece's first and last pose (while they take at most half the budget) and evenly spaced
    poses between, ``max_samples`` in all; the first and last pose always."""
    piece = np.asarray(piece)
    n = len(piece)
    max_samples = max(2, int(max_samples))
    if n <= max_samples:
        return np.arange(n)
    first = np.flatnonzero(np.r_[True, piece[1:] != piece[:-1]])
    ends = np.unique(np.r_[first, first[1:] - 1, n - 1])
    keep = ends if len(ends) <= max_samples // 2 else np.array([0, n - 1])
    rest = np.setdiff1d(np.arange(n), keep)  # more than max_samples - len(keep) poses
    pick = np.round(np.linspace(0, len(rest) - 1, max_samples - len(keep))).astype(np.int64)
    return np.union1d(keep, rest[pick])  # distinct: exactly max_samples


def station_bases(report: ReachReport) -> tuple[BasePose, ...]:
    """Each station's robot base in the part frame."""
    if report.stations:
        return tuple(st.base for st in report.stations)
    return report.bases or (report.base,)


def arm_chains(model: RobotModel, joints: np.ndarray, bases: list[BasePose]) -> np.ndarray:
    """``(S, nq + 2, 3)`` mm: the joint origins, the flange and the nozzle at each row of
    ``joints`` ``(S, nq)`` (rad; track mm) in the part frame of that row's base; NaN rows
    where a joint is NaN."""
    joints = np.asarray(joints, dtype=np.float64)
    out = np.full((len(joints), model.nq + 2, 3), np.nan)
    for i, (q, base) in enumerate(zip(joints, bases)):
        if np.all(np.isfinite(q)):
            out[i] = base.to_part(model.origins_mm(q))
    return out


def arm_block(
    report: ReachReport,
    model: RobotModel,
    layer: str = "plan",
    max_samples: int = MAX_SAMPLES,
) -> dict[str, Any]:
    """The page's ``robot`` block (schema: :mod:`paintnet.viz.view3d`) of ``report``, whose
    poses are those of the view's layer ``layer`` in order."""
    n = report.num_poses
    station = report.station_of_pose()
    piece = report.piece_index if report.piece_index is not None else np.zeros(n, np.int64)
    idx = sample_poses(piece, max_samples)
    bases = station_bases(report)
    chain = arm_chains(model, report.joints[idx], [bases[int(k)] for k in station[idx]])
    drawn = np.all(np.isfinite(chain), axis=(1, 2))
    status = np.array([STATUSES.index(str(s)) for s in report.status[idx]], dtype=np.uint8)
    radii = np.append(model.link_radius_mm[: model.nq], model.gun.radius_mm)
    stations = []
    for k, base in enumerate(bases):
        st = report.stations[k] if report.stations else None
        stations.append(
            {
                "base": [base.x_mm, base.y_mm, base.z_mm, base.yaw_deg],
                "positioner_deg": None if st is None else st.positioner_deg,
                "lift_mm": None if st is None else st.lift_mm,
            }
        )
    hanger = report.positioner
    if hanger is not None:
        note = HANGER_NOTE
    elif len(bases) > 1:
        note = "one robot per station, each at its own base around the part"
    else:
        note = ""
    return {
        "name": report.robot,
        "layer": layer,
        "num_poses": int(n),
        "samples": int(len(idx)),
        "points": int(model.nq + 2),
        "pose": _b64(idx, "<u4"),
        "piece": _b64(piece[idx], "<u4"),
        "station": _b64(station[idx], "<u2"),
        "status": _b64(status, "<u1"),
        "drawn": _b64(drawn, "<u1"),
        "chain": _b64(np.nan_to_num(chain, nan=0.0).reshape(-1), "<f4"),
        "statuses": list(STATUSES),
        "failed": list(FAILED),
        "warned": list(WARNED),
        "radii_mm": [float(r) for r in radii],
        "stations": stations,
        "positioner": None
        if hanger is None
        else {"kind": "hanger", "axis_mm": [hanger.axis_x_mm, hanger.axis_y_mm]},
        "note": note,
        "summary": {
            "reachable_without_collision_percent": round(
                report.reachable_without_collision_percent, 3
            ),
            "reachable_percent": round(report.reachable_percent, 3),
            "ok_percent": round(report.ok_percent, 3),
            "cycle_time_s": round(report.cycle_time_s, 3),
            "program_cycle_time_s": round(report.program_cycle_time_s, 3),
            "stations": len(bases),
            "status_counts": {s: report.count(s) for s in STATUSES},
        },
    }


def reach_model(report: ReachReport, source: str | Path | None = None) -> RobotModel:
    """The robot model ``report`` was checked with, rebuilt as ``paintnet reach`` built it:
    :attr:`ReachReport.robot_source` (a built-in name, a DH table or a URDF; files written
    before it was recorded: the built-in ``robot`` name), the config's gun and the track.
    A robot file that is gone, or a model whose joints differ from the report's, is an
    :class:`~paintnet.errors.InputError` naming ``source`` (the reach.json)."""
    spec = report.robot_source
    if spec is None:
        if report.robot not in builtin_robots():
            raise InputError(
                f"it does not say which robot file {report.robot!r} was loaded from (written "
                "before reach.json recorded it): run paintnet reach again",
                source,
            )
        spec = report.robot
    if spec not in builtin_robots() and not Path(spec).is_file():
        raise InputError(f"the robot file it was checked with is gone: {spec}", source)
    cfg = report.config
    gun = Gun(cfg.gun_length_mm, cfg.gun_radius_mm, cfg.gun_angle_deg)
    model = load_robot(spec, gun=gun, track_mm=report.track_mm)
    if tuple(model.joint_names) != tuple(report.joint_names):
        raise InputError(
            f"the robot {spec} now has joints {list(model.joint_names)}, the check had "
            f"{list(report.joint_names)}",
            source,
        )
    return model


def model_error_mm(report: ReachReport, model: RobotModel, program: Program, k: int = 64) -> float:
    """Largest distance (mm) between the nozzle ``model`` puts at ``report``'s joints and the
    program's nozzle (deposit point less the standoff along the spray) over up to ``k``
    evenly spaced solved, reachable poses; 0 with none."""
    solved = np.flatnonzero(report.reachable & np.all(np.isfinite(report.joints), axis=1))
    if not len(solved):
        return 0.0
    pick = solved[np.unique(np.round(np.linspace(0, len(solved) - 1, k)).astype(np.int64))]
    bases = station_bases(report)
    station = report.station_of_pose()
    poses = program.poses[pick]
    d = poses[:, 3:] / np.linalg.norm(poses[:, 3:], axis=1, keepdims=True)
    want = poses[:, :3] - report.config.standoff_mm * d
    worst = 0.0
    for i, w in zip(pick, want):
        tcp, _ = model.tcp(report.joints[i])
        got = bases[int(station[i])].to_part(tcp[None])[0]
        worst = max(worst, float(np.linalg.norm(got - w)))
    return worst


def reach_view_arm(
    reach_path: str | Path,
    program: Program,
    out: str | Path | None = None,
    layer: str = "program",
) -> dict[str, Any]:
    """``paintnet view --reach``: the arm block of the ``paintnet reach`` result
    ``reach_path`` (its ``reach.json``) for ``program``, the trajectory it checked.

    One-line :class:`~paintnet.errors.InputError` s naming the file: an ``out`` that is not
    ``.html`` (the arm lives in the 3-D page), a reach.json that is missing, not JSON, not
    ``paintnet-reach`` or without per-pose data (:func:`~paintnet.robot.check.read_reach`),
    one of another program (pose or stroke count), a robot file gone or changed
    (:func:`reach_model`; the rebuilt arm must put the checked nozzles within
    :data:`MODEL_TOL_MM` of the program's).
    """
    if out is not None and Path(out).suffix.lower() != ".html":
        raise InputError("--reach draws the robot arm in the 3-D view: give --out FILE.html", out)
    report = read_reach(reach_path)
    if report.num_poses != program.num_poses:
        raise InputError(
            f"it checked {report.num_poses} poses, the trajectory has {program.num_poses}: "
            "the reach check of another program",
            reach_path,
        )
    strokes = report.num_strokes_in()
    if report.stroke_station is not None and strokes != program.num_strokes:
        raise InputError(
            f"it checked {strokes} strokes, the trajectory has {program.num_strokes}: the "
            "reach check of another program",
            reach_path,
        )
    model = reach_model(report, reach_path)
    err = model_error_mm(report, model, program)
    if err > MODEL_TOL_MM:
        raise InputError(
            f"the rebuilt robot puts checked nozzles {err:.1f} mm from the trajectory's: "
            "the check of another program, or the robot file changed since",
            reach_path,
        )
    return arm_block(report, model, layer)
