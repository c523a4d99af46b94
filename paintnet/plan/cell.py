"""The robot cell in the plan's loop: check the program on a robot, re-plan around what fails.

The simulator alone says nothing of the arm: a plan whose every nozzle is clear may still put the
forearm into a shelf's cell or ask a joint for more than its range (issue #23). With a cell
(``--cell``), :func:`paintnet.plan.pipeline.plan_part` checks each program it makes with
``paintnet reach``'s own code (:func:`paintnet.robot.check_program`, automatic placement) and,
while fewer than ``goal_percent`` of the poses are reachable without collision, blocks the
failing poses (:meth:`paintnet.plan.clearance.PoseCheck.block`: a pose near one of them, aimed
alike, is refused) and plans again: refine re-aims those sketch poses (other directions in the
cone, then leaning out) or drops them, and completion re-solves without them, adding passes
where the film falls short. The round with the most such poses is kept, and its added passes
are re-ordered so each cell state's run together (:func:`regroup`). With ``follow_joints``
(off by default: it floods the film where the wrist turns) the intervals the joints cannot
follow at their limits are slowed to what they can (:func:`follow_joints`).

Cells: ``robot`` — one robot (``stations`` placements, default one) on a base placed
automatically; ``hanger`` — one robot and the part on a rotary hanger with ``stations`` angles
(default 4), for parts painted all round; ``auto`` — the hanger when the program sprays the
part from all sides, else one robot (:func:`pick_cell`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from paintnet.config_keys import JsonConfig, setting
from paintnet.errors import InputError
from paintnet.program import Program, Timing

CELLS = ("none", "auto", "robot", "hanger")
FAILED = ("unreachable", "joint_limit", "collision")
"""Statuses a pose cannot be run with: the cell check's goal counts the others."""
BACK_SHARE = 0.05


@dataclass(frozen=True)
class CellConfig(JsonConfig):
    """The robot cell the plan is checked and fixed on (mm, degrees at this boundary)."""

    CONFIG_NAME = "cell config"

    cell: str = setting("none", "robot cell checked in the loop", choices=CELLS)
    robot: str = "irb6640"
    """A built-in robot, a DH table ``.json`` or a ``.urdf`` (as ``paintnet reach --robot``)."""
    stations: int = setting(
        0, "hanger angles or robot placements (0: 4 with the hanger, 1 with one robot)", low=0
    )
    rounds: int = setting(2, "re-plans after the first check, while poses fail", low=0)
    goal_percent: float = setting(
        99.0, "share of poses reachable without collision that ends the loop", low=0, high=100
    )
    block_radius_mm: float = setting(
        30.0, "a pose this close to a failed one, aimed alike, is refused", low=0, low_open=True
    )
    block_angle_deg: float = setting(
        15.0, "'aimed alike': spray directions within this angle", low=0, high=180
    )
    follow_joints: bool = setting(
        False, "slow the intervals the joints cannot follow at their speed limits (film!)"
    )
    """Off by default: the slow-downs gather where the wrist turns (a shelf's cells, a
    serpentine's turns), so the film there floods: an expert-as-sketch shelf plan went from
    film CV 0.18 to 1.03 (9 608 intervals slowed), a no-sketch one from 0.15 to 1.02
    (docs/REACH.md). The cell check prices those intervals at the joints' time in the robot's
    cycle either way; writing speeds the joints follow without flooding needs the caps inside
    the speed LP (not built)."""
    regroup: bool = True
    """Re-order the added passes so that each cell state's run together (:func:`regroup`),
    kept when the robot's cycle is shorter."""
    switch_s: float = setting(
        1.5, "a move between cell states, priced as this many seconds of air move", low=0
    )
    gun_length_mm: float = 300.0
    gun_radius_mm: float = 40.0
    loop_max_poses: int = setting(
        8000, "the loop's checks look at about this many poses; the final one at all", low=2
    )

    def __post_init__(self) -> None:
        if self.cell not in CELLS:
            raise InputError(f"unknown cell {self.cell!r}: use one of {', '.join(CELLS)}")

    @property
    def active(self) -> bool:
        return self.cell != "none"


def pick_cell(program: Program, cell: str, stations: int = 0) -> tuple[str, int]:
    """``(positioner, stations)`` for ``cell``: ``("hanger", 4)`` or ``("none", 1)`` (one robot)
    unless ``stations`` says otherwise. ``auto``: the hanger when more than
    :data:`BACK_SHARE` of the mostly horizontal sprays come from behind the main side (their
    horizontal part against the mean one; no main side at all: all round), one robot when the
    part is sprayed from one side. On generated parts (seeds 31, 77): cuboids 44-46 % from
    behind, windows (front and back) 28-35 %, containers 29-41 %, shelves (front only, its cells
    leaned into sideways) 14-16 % — the expert of a shelf runs in the hanger cell too."""
    if cell == "auto":
        d = program.poses[:, 3:5]
        n = np.linalg.norm(d, axis=1)
        keep = n > 0.2  # mostly horizontal sprays say which side the robot stands
        cell = "robot"
        if keep.any():
            h = d[keep] / n[keep, None]
            mean = h.mean(axis=0)
            norm = float(np.linalg.norm(mean))
            if norm < 0.05 or float(np.mean(h @ (mean / norm) < -0.5)) > BACK_SHARE:
                cell = "hanger"
    if cell == "hanger":
        return "hanger", stations or 4
    return "none", stations or 1


def robot_model(cfg: CellConfig) -> Any:
    """The cell's robot (:func:`paintnet.robot.load_robot`) with its gun; needs the ``robot``
    extra (a one-line error without it)."""
    from paintnet.robot import Gun, load_robot

    return load_robot(cfg.robot, gun=Gun(cfg.gun_length_mm, cfg.gun_radius_mm, 0.0))


def check_fits(mesh, model, name: str = "the part") -> None:
    """Refuse, in one line, a part the cell cannot hold: wider than twice the robot's reach
    (gun included), so the middle of its largest face is out of reach from any side."""
    ext = np.ptp(np.asarray(mesh.vertices, dtype=np.float64), axis=0)
    reach = float(model.reach_mm())
    if float(ext.max()) > 2.0 * reach:
        raise InputError(
            f"{name} is {ext.max():.0f} mm across but the {model.name} reaches {reach:.0f} mm "
            "with its gun: the middle of the part is out of reach from any side (the cell "
            "cannot hold it; a larger robot or a track, or split the part)"
        )


def check_cell(program: Program, timing: Timing, mesh, cfg: CellConfig, model=None):
    """``(report, positioner, stations)``: ``program`` checked in the cell ``cfg`` names."""
    from paintnet.robot import ReachConfig, check_program

    positioner, stations = pick_cell(program, cfg.cell, cfg.stations)
    rep = check_program(
        program,
        mesh=mesh,
        timing=timing,
        robot=model if model is not None else robot_model(cfg),
        base="auto",
        config=ReachConfig(gun_length_mm=cfg.gun_length_mm, gun_radius_mm=cfg.gun_radius_mm),
        stations=stations,
        positioner=positioner,
    )
    return rep, positioner, stations


def thin_for_check(
    program: Program, timing: Timing, max_poses: int
) -> tuple[Program, Timing, np.ndarray]:
    """``(program, timing, index)``: every k-th pose of each stroke (its ends kept), about
    ``max_poses`` in all, timed as the full program runs (each thinned interval takes the
    time of the intervals it spans); ``index`` the poses' indices in ``program``. The loop's
    checks need only where poses fail, not every pose of a densely sampled program (an expert
    of the generator has a pose every 4 ms)."""
    n = program.num_poses
    if n <= max_poses:
        return program, timing, np.arange(n)
    k = int(np.ceil(n / max_poses))
    keep = []
    for a, b in zip(program.stroke_starts, program.stroke_starts + program.stroke_lengths):
        keep.append(np.unique(np.append(np.arange(a, b, k), b - 1)))
    index = np.concatenate(keep)
    thin = Program(program.poses[index], program.stroke_index[index], program.stroke_ids)
    clock = np.concatenate([[0.0], np.cumsum(timing.interval_durations_s(program))])
    dur = np.diff(clock[index])
    step = np.linalg.norm(np.diff(thin.poses[:, :3], axis=0), axis=1)
    speeds = np.full(len(index), float(timing.air_speed_mm_s))
    ok = dur > 0
    speeds[:-1][ok] = step[ok] / dur[ok]
    speeds[speeds <= 0] = float(timing.air_speed_mm_s)  # zero-length intervals: any speed
    return thin, Timing.per_pose_speed(speeds.tolist(), timing.air_speed_mm_s), index


def failed_poses(report) -> np.ndarray:
    """``(N,)`` bool: the poses the robot cannot run (:data:`FAILED`)."""
    return np.isin(np.asarray(report.status), FAILED)


def follow_joints(
    program: Program,
    pose_speeds_mm_s: np.ndarray,
    joints: np.ndarray,
    max_speed: np.ndarray,
    min_speed_mm_s: float = 0.0,
    skip: np.ndarray | None = None,
) -> tuple[np.ndarray, int]:
    """``(speeds, slowed)``: per-pose speeds (pose ``i`` runs to ``i + 1``) lowered where the
    slowest joint needs longer than the interval at its limit (``joints`` ``(N, nq)`` radians,
    NaN where unsolved: not slowed; ``max_speed`` ``(nq,)`` per second), so the program's time
    is the robot's, but never below ``min_speed_mm_s``: a stretch the joints cannot follow even
    then (a wrist turning over at a serpentine's turn) would flood the part with paint, and is
    left to the cell check's ``speed_limit``. ``skip`` ``(N,)``: poses whose arriving interval
    is left as it is (a wrist flip: a jump, not a speed). ``slowed``: intervals changed."""
    v = np.asarray(pose_speeds_mm_s, dtype=np.float64).copy()
    if program.num_poses < 2:
        return v, 0
    same = program.stroke_index[1:] == program.stroke_index[:-1]
    if skip is not None:
        same = same & ~np.asarray(skip, dtype=bool)[1:]
    step = np.linalg.norm(np.diff(program.poses[:, :3], axis=0), axis=1)
    dq = np.abs(np.diff(np.asarray(joints, float), axis=0))
    need = np.nan_to_num(dq / np.maximum(np.asarray(max_speed, float), 1e-12), nan=0.0).max(axis=1)
    need *= 1.0 + 1e-3  # above the check's own tolerance
    slow = same & (need > 0) & (step > 0) & (step / v[:-1] < need)  # a pause keeps its speed
    new = np.maximum(step[slow] / np.where(slow, need, 1.0)[slow], min_speed_mm_s)
    changed = new < v[:-1][slow]
    idx = np.flatnonzero(slow)[changed]
    v[idx] = new[changed]
    return v, int(len(idx))


def station_groups(report) -> np.ndarray:
    """``(S,)`` a label per stroke of the checked program: the cell state (robot, hanger angle,
    lift) of the station running most of it; strokes with one label need no positioner move
    or robot change between them."""
    states: list[Any] = [(st.robot, st.positioner_deg, st.lift_mm) for st in report.stations]
    states = states or [None]
    index: dict[Any, int] = {}
    label = [index.setdefault(states[int(k)], len(index)) for k in report.stroke_station]
    return np.asarray(label, dtype=np.int64)


def regroup(
    program: Program,
    pose_speeds_mm_s: np.ndarray,
    from_sketch_stroke: np.ndarray,
    groups: np.ndarray,
    switch_mm: float,
    standoff_mm: float,
) -> tuple[np.ndarray, np.ndarray]:
    """``(order, flipped)`` of the strokes for the cell: the strokes with sketch poses keep
    their order and direction, the others are re-inserted (:func:`paintnet.plan.order.
    insert_tour`) with a move between two cell states priced ``switch_mm`` of air distance, so
    a station's passes run together instead of the positioner turning between them."""
    from paintnet.plan.order import insert_tour

    strokes = program.strokes()
    keep = np.flatnonzero(from_sketch_stroke)
    rest = np.flatnonzero(~np.asarray(from_sketch_stroke, dtype=bool))
    first = np.concatenate([keep, rest])
    order, flip = insert_tour(
        [strokes[k] for k in first], len(keep), standoff_mm, groups[first], switch_mm
    )
    return first[np.asarray(order, dtype=np.int64)], np.asarray(flip, dtype=bool)


def summary(report, positioner: str, stations: int) -> dict[str, Any]:
    """``plan.json`` → ``reach``: the reach.json summary and the cell it was checked in."""
    d = report.to_dict(per_pose=False)
    d["cell"] = {"positioner": positioner, "stations": stations}
    return d
