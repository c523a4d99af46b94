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
from paintnet.robot.cell import BasePose
from paintnet.robot.ik import seeds, solve_ik
from paintnet.robot.model import RobotModel
from paintnet.robot.solve import evaluate, sub_timing

log = logging.getLogger(__name__)

DIRECTIONS = 8
GAP_FRACTIONS = (0.3, 0.45, 0.6)
"""Base-to-part-side distances as fractions of the arm's reach (nozzle from the first joint)."""
HEIGHTS_MM = (0.0, -400.0, 400.0, -900.0)
"""Shoulder heights relative to the part's (or a stroke's) centre, the most comfortable first."""
STROKE_GAP_FRACTIONS = (0.5, 0.35)
"""Nozzle-to-base distances of the bases facing one stroke, as fractions of the reach."""
SHORTLIST = 8
SAMPLE_POSES = 16
SAMPLE_SEEDS = 2
FULL_CHECKS = 3
HANGER_FULL_CHECKS = 2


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
    centre = 0.5 * (part_lo + part_hi)
    half = 0.5 * (part_hi - part_lo)
    shoulder_z = float(
        robot.origins_mm(np.clip(np.zeros(robot.nq), robot.lower, robot.upper))[
            2 if robot.track_mm is not None else 1, 2
        ]
    )
    heights = {centre[2] - shoulder_z + dz for dz in HEIGHTS_MM}
    reach = robot.reach_mm()
    out = []
    for j in range(DIRECTIONS):
        phi = 2 * math.pi * j / DIRECTIONS
        u = np.array([math.cos(phi), math.sin(phi)])
        # Distance from the centre to the box side along u.
        side = float(
            np.min(np.where(np.abs(u) > 1e-9, half[:2] / np.maximum(np.abs(u), 1e-9), np.inf))
        )
        yaw = math.degrees(phi + math.pi)  # base x axis towards the part
        for gap in (f * reach for f in GAP_FRACTIONS):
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


def stroke_candidates(robot: RobotModel, program: Program, standoff_mm: float) -> list[Any]:
    """Bases facing each stroke: behind the gun at a comfortable distance (a side stroke), or
    beside it (a stroke spraying up or down), at several heights."""
    reach = robot.reach_mm()
    shoulder_z = float(
        robot.origins_mm(np.clip(np.zeros(robot.nq), robot.lower, robot.upper))[
            2 if robot.track_mm is not None else 1, 2
        ]
    )
    out = []
    for s in program.strokes():
        nozzle = s[:, :3] - standoff_mm * s[:, 3:6]
        c = nozzle.mean(axis=0)
        m = s[:, 3:6].mean(axis=0)
        h = m[:2]
        if np.linalg.norm(h) > 0.3:
            dirs = [h / np.linalg.norm(h)]
        else:
            dirs = [np.array([math.cos(a), math.sin(a)]) for a in np.arange(4) * math.pi / 2]
        for u in dirs:
            yaw = math.degrees(math.atan2(u[1], u[0]))  # base x axis along the spray
            for f in STROKE_GAP_FRACTIONS:
                xy = c[:2] - f * reach * u
                for dz in HEIGHTS_MM:
                    z = c[2] + dz - shoulder_z
                    if robot.track_mm is not None:
                        ty = np.array([-u[1], u[0]])
                        xy0 = xy - 0.5 * robot.track_mm * ty
                        out.append(BasePose(float(xy0[0]), float(xy0[1]), float(z), yaw))
                    else:
                        out.append(BasePose(float(xy[0]), float(xy[1]), float(z), yaw))
    return out


def _stroke_owner(program: Program) -> list[int]:
    """Stroke index of each base :func:`stroke_candidates` returns, in the same order."""
    owner = []
    for k, s in enumerate(program.strokes()):
        h = s[:, 3:6].mean(axis=0)[:2]
        per = len(HEIGHTS_MM) * len(STROKE_GAP_FRACTIONS) * (1 if np.linalg.norm(h) > 0.3 else 4)
        owner += [k] * per
    return owner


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


def _sample_score(
    robot: RobotModel, base: Any, nozzles: np.ndarray, axes: np.ndarray, cfg: Any
) -> int:
    """How many sample poses (part frame) the arm solves from this base (IK from a few seeds)."""
    nb, ab = base.to_base(nozzles), axes @ base.rotation()
    hits = 0
    for p, a in zip(nb, ab):
        for q0 in seeds(robot, p, count=SAMPLE_SEEDS):
            if solve_ik(
                robot, p, a, q0, max_iter=60, position_tol_mm=1.0, axis_tol_rad=0.01
            ).converged:
                hits += 1
                break
    return hits


def _subprogram(program: Program, strokes: np.ndarray) -> Program:
    all_strokes = program.strokes()
    return Program.from_strokes(
        [all_strokes[k] for k in strokes], [int(program.stroke_ids[k]) for k in strokes]
    )


PLACEMENT_OK = ("ok", "speed_limit", "wrist_flip", "singular")
"""Statuses a placement counts as run: on a thinned program joint steps are long, so speed and
jump checks (done at full resolution afterwards) would misjudge it."""


def _ok_per_stroke(status: np.ndarray, program: Program) -> np.ndarray:
    ok = np.isin(status, PLACEMENT_OK).astype(float)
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
    timing = timing.per_stroke_view(program)  # placement thins strokes; it times them whole
    d = program.poses[:, 3:6]
    nozzles = program.poses[:, :3] - cfg.standoff_mm * d
    pts = nozzles if mesh is None else np.vstack([nozzles, np.asarray(mesh.vertices)])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    shell = _shell(robot)
    thin = thin_program(program, cfg.placement_poses)
    ring = candidates(robot, nozzles, lo, hi)
    cands = ring + stroke_candidates(robot, thin, cfg.standoff_mm)
    owners = [-1] * len(ring) + _stroke_owner(thin)
    # The robot stands beside the part, never inside its footprint (plus a margin).
    margin = 150.0
    keep = [
        i
        for i, c in enumerate(cands)
        if not (
            lo[0] - margin < c.x_mm < hi[0] + margin and lo[1] - margin < c.y_mm < hi[1] + margin
        )
    ] or list(range(len(cands)))
    cands = [cands[i] for i in keep]
    _owner = [owners[i] for i in keep]
    flanges = thin.poses[:, :3] - (cfg.standoff_mm + cfg.gun_axial_mm) * thin.poses[:, 3:6]
    axes = thin.poses[:, 3:6]
    proxies = np.array([_proxy(robot, c, flanges, axes, shell) for c in cands])  # (C, M)
    bases: list[Any] = []
    share = np.zeros((0, thin.num_strokes))
    todo = np.arange(thin.num_strokes)
    covered = np.zeros(thin.num_strokes)  # best share of each stroke over chosen stations
    chosen: set[int] = set()
    for _ in range(max(1, stations)):
        sub = _subprogram(thin, todo)
        st_timing = sub_timing(timing, todo)
        mask = np.isin(thin.stroke_index, todo)
        free = np.array([i not in chosen for i in range(len(cands))])
        if not bases:
            # The best by the cheap test, and the bases facing the largest stroke.
            gain_proxy = np.where(free, proxies[:, mask].sum(axis=1), -1)
            short = np.argsort(-gain_proxy, kind="stable")[:SHORTLIST]
            largest = int(np.argmax(thin.stroke_lengths))
            own = [i for i in range(len(cands)) if _owner[i] == largest]
            short = np.array(list(dict.fromkeys([*own, *short.tolist()])))
            pick = np.flatnonzero(mask)
        else:
            # The stroke with the most poses no station runs yet, and the bases facing it.
            missing = (1.0 - covered[todo]) * thin.stroke_lengths[todo]
            worst = int(todo[np.argmax(missing)])
            own = [i for i in range(len(cands)) if _owner[i] == worst and free[i]]
            short = np.array(own or np.flatnonzero(free)[:SHORTLIST])
            pick = np.flatnonzero(thin.stroke_index == worst)
        pick = pick[np.linspace(0, len(pick) - 1, min(SAMPLE_POSES, len(pick))).astype(int)]
        nz = thin.poses[pick, :3] - cfg.standoff_mm * thin.poses[pick, 3:6]
        scores = [_sample_score(robot, cands[ci], nz, thin.poses[pick, 3:6], cfg) for ci in short]
        order = short[np.argsort(-np.array(scores), kind="stable")]
        best, best_gain, best_share = int(order[0]), -1.0, np.zeros(len(todo))
        for ci in order[:FULL_CHECKS]:
            status, _, _ = evaluate(robot, sub, cands[ci], st_timing, collider, cfg)
            per = _ok_per_stroke(status, sub)
            # Gain: poses this station runs that no chosen station runs yet.
            gain = float(np.sum(np.maximum(per - covered[todo], 0.0) * sub.stroke_lengths))
            log.debug("base %s: gain %.0f of %d", cands[ci], gain, sub.num_poses)
            if gain > best_gain + 1e-9:
                best, best_gain, best_share = int(ci), gain, per
        if best_gain <= 0 and bases:
            break
        chosen.add(best)
        row = np.zeros(thin.num_strokes)
        row[todo] = best_share
        bases.append(cands[best])
        share = np.vstack([share, row])
        covered = share.max(axis=0)
        todo = np.flatnonzero(covered < 1.0)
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


# --- a rotary hanger: one robot, the part turned between face-runs ---------------------------

HANGER_CLEARANCE_MM = 300.0
"""Gap between the circle the turning part sweeps and the robot's first axis (its column)."""
HANGER_GAP_FRACTIONS = (0.0, 0.12, 0.25)
"""Further base distances from that circle, as fractions of the arm's reach."""
HANGER_COMFORT_FRACTIONS = (0.45, 0.3)
"""Nozzle-to-column distances, as fractions of the reach, of the bases tried when none of the
default ones runs :data:`HANGER_RETRY_SCORE` of the thinned poses (two of the one-robot ring's
:data:`GAP_FRACTIONS`)."""
HANGER_RETRY_SCORE = 0.99
"""Share of the thinned poses below which :func:`auto_hanger` also tries those bases."""


def run_shares(
    robot: RobotModel,
    program: Program,
    bases: list[BasePose],
    timing: Timing,
    collider: Any,
    cfg: Any,
    allowed: np.ndarray | None = None,
) -> np.ndarray:
    """``(K, S)`` share of each stroke's poses that each base runs (statuses in
    :data:`PLACEMENT_OK`), every stroke solved from every base (``allowed`` ``(K, S)``: only
    those; the others count 0)."""
    out = np.zeros((len(bases), program.num_strokes))
    for k, b in enumerate(bases):
        strokes = np.arange(program.num_strokes) if allowed is None else np.flatnonzero(allowed[k])
        if not len(strokes):
            continue
        sub = _subprogram(program, strokes)
        status, _, _ = evaluate(robot, sub, b, sub_timing(timing, strokes), collider, cfg)
        out[k, strokes] = _ok_per_stroke(status, sub)
    return out


LOST_POSE_S = 60.0
"""What :func:`assign_runs` prices one pose of the assignment copy a station does not run at,
in seconds of cycle: far above any hanger move (at most 3 s for a half turn, 3.6 s for the
largest hoist step), so the assignment never gives up a pose some state runs to save a move."""
FILL_ROUNDS = 6
"""Rounds of :func:`auto_hanger` solving a run from its neighbours' states where the reach-shell
test had not offered them (each round can extend a state's chain by one run either way)."""


def change_seconds(
    states: list[tuple[float, float]], speed_deg_s: float = 60.0, lift_speed_mm_s: float = 250.0
) -> np.ndarray:
    """``(K, K)`` seconds the hanger takes between states ``(angle_deg, lift_mm)``: the longer
    of the turn (the short way round) and the hoist; :func:`~paintnet.robot.check.cycle_times`
    times the cycle's moves with it."""
    a = np.array([s[0] for s in states], float)
    h = np.array([s[1] for s in states], float)
    turn = np.abs((a[None, :] - a[:, None] + 180.0) % 360.0 - 180.0) / speed_deg_s
    return np.maximum(turn, np.abs(h[None, :] - h[:, None]) / lift_speed_mm_s)


def assign_runs(
    share: np.ndarray,
    lengths: np.ndarray,
    stroke: np.ndarray,
    change_s: np.ndarray | None = None,
    switch_s: float = 1.5,
    lost_pose_s: float = LOST_POSE_S,
) -> np.ndarray:
    """``(R,)`` station of every run (runs in program order): the assignment of least cost, by
    dynamic programming over the runs (Viterbi).

    A run ``r`` on station ``k`` costs ``lost_pose_s`` for each of its ``lengths[r]`` poses that
    station does not run (``(1 - share[k, r]) * lengths[r]``); moving from one run's station
    ``a`` to the next run's ``b != a`` costs ``change_s[a, b]`` (the hanger's move; default 1 s
    for every change), plus ``switch_s`` when the two runs are of one stroke (``stroke``: each
    run's stroke), where the change cuts the stroke and adds an air move out and back in.
    So a run stays on the previous run's station, across a stroke's end too, whenever that
    station runs as much of it as any; of two equally good chains of states the one with the
    shorter moves wins. Ties: the lower station index."""
    share = np.asarray(share, float)
    k_n, r_n = share.shape
    if r_n == 0:
        return np.zeros(0, dtype=np.int64)
    lengths = np.asarray(lengths, float)
    stroke = np.asarray(stroke)
    off = 1.0 - np.eye(k_n)
    move = off if change_s is None else np.asarray(change_s, float) * off
    unary = lost_pose_s * (1.0 - share) * lengths[None, :]
    cost = unary[:, 0].copy()
    back = np.zeros((r_n, k_n), dtype=np.int64)
    cols = np.arange(k_n)
    for r in range(1, r_n):
        trans = move + (switch_s * off if stroke[r] == stroke[r - 1] else 0.0)
        total = cost[:, None] + trans  # (previous station, this run's station)
        back[r] = np.argmin(total, axis=0)
        cost = total[back[r], cols] + unary[:, r]
    out = np.zeros(r_n, dtype=np.int64)
    out[-1] = int(np.argmin(cost))
    for r in range(r_n - 1, 0, -1):
        out[r - 1] = back[r, out[r]]
    return out


REPAIR_LIFTS_MM = (100.0, -100.0, 200.0, -200.0, 300.0, -300.0, 600.0, -600.0, 900.0, -900.0)
"""Hoist moves the repair tries for a failing run, nearest first. The 100 and 200 mm steps are
for runs that fold the arm at a limit by a little: on generated shelf 0001 (seed 7) the middle
cell's two deepest loop stations stopped at a joint limit from every state ±300 mm or more
away and from ±30° (also ±45°, ±60°) turns; with these steps 6 of their 8 poses run (97.5 % →
99.38 % of the thinned program; docs/REACH.md)."""
REPAIR_TURNS_DEG = (30.0, -30.0)
"""Hanger turns the repair tries for a failing run (at its own and each moved lift)."""
LIFT_STEP_MM = 100.0
"""Lifts the repair adds are rounded to this, so nearby runs share one hanger state."""


def repair_states(angle_deg: float, lift_mm: float) -> list[tuple[float, float]]:
    """Hanger states ``(angle_deg, lift_mm)`` to retry a run that fails from ``(angle_deg,
    lift_mm)``, the likeliest first: the hoist moved (a tall face's pass whose low or high end
    sits where the arm folds or stretches to a limit: measured on a 1 447 mm box, the passes
    failing at the hanger's three fixed heights ran whole 600 mm higher), then the part turned
    a little at each of those heights (a pass near a face's edge, or a face between two of the
    fixed angles)."""
    moved = [float(round((lift_mm + d) / LIFT_STEP_MM) * LIFT_STEP_MM) for d in REPAIR_LIFTS_MM]
    lifts = [float(lift_mm), *moved]
    out = [(float(angle_deg % 360.0), v) for v in moved]
    out += [(float((angle_deg + t) % 360.0), v) for v in lifts for t in REPAIR_TURNS_DEG]
    return list(dict.fromkeys(out))


def hanger_bases(
    robot: RobotModel,
    part_lo: np.ndarray,
    part_hi: np.ndarray,
    swept_mm: float,
    axis: Any,
    distances_mm: list[float] | None = None,
) -> list[BasePose]:
    """Robot bases (cell frame) for a hanger: on the −x side of the axis, facing it, outside the
    swept circle, at several distances (default: :data:`HANGER_GAP_FRACTIONS` of the reach
    beyond the circle and its clearance) and shoulder heights (a track runs along base y,
    centred on the axis)."""
    centre_z = 0.5 * (part_lo[2] + part_hi[2])
    shoulder_z = float(
        robot.origins_mm(np.clip(np.zeros(robot.nq), robot.lower, robot.upper))[
            2 if robot.track_mm is not None else 1, 2
        ]
    )
    reach = robot.reach_mm()
    if distances_mm is None:
        distances_mm = [swept_mm + HANGER_CLEARANCE_MM + f * reach for f in HANGER_GAP_FRACTIONS]
    out = []
    for r in distances_mm:
        for dz in HEIGHTS_MM:
            y0 = axis.axis_y_mm - (0.5 * robot.track_mm if robot.track_mm is not None else 0.0)
            out.append(BasePose(axis.axis_x_mm - r, y0, centre_z - shoulder_z + dz, 0.0))
    return out


def comfort_distances_mm(
    robot: RobotModel, swept_mm: float, nozzle_radius_mm: float
) -> list[float]:
    """Base distances from the hanger's axis that put nozzles at ``nozzle_radius_mm`` from the
    axis :data:`HANGER_COMFORT_FRACTIONS` of the reach from the robot's column, those outside
    the swept circle's clearance only. A part small against the arm needs them: just outside its
    circle the nozzles sit too near the column for the joints (a 400 mm cube on the irb6640:
    every pose at a joint limit from each of the default bases)."""
    near = swept_mm + HANGER_CLEARANCE_MM
    out = [nozzle_radius_mm + f * robot.reach_mm() for f in HANGER_COMFORT_FRACTIONS]
    return [r for r in out if r > near]


def auto_hanger(
    robot: RobotModel,
    program: Program,
    mesh: Any,
    timing: Timing,
    collider: Any,
    cfg: Any,
    angles: int,
    hanger: Any,
    run_stroke: np.ndarray | None = None,
) -> tuple[BasePose, list[tuple[float, float]], np.ndarray, float]:
    """One robot base (cell frame) and ``angles`` hanger angles (equally spaced) for a program
    whose strokes are face-runs (:mod:`paintnet.robot.runs`).

    Candidate bases (:func:`hanger_bases`) are ranked by the cheap reach-shell test over all
    angles; the best :data:`HANGER_FULL_CHECKS` are solved in full on the thinned program from
    every angle. When none runs :data:`HANGER_RETRY_SCORE` of it, the bases of
    :func:`comfort_distances_mm` are ranked and solved the same way and the best of all is
    kept. When the program sprays up (a bottom face) or down (a top face) and the base stands
    too high or too low for that, every angle is offered again with the part hoisted or
    lowered (:func:`nozzle_height_mm`).
    Each run is then also solved from the states :func:`assign_runs` gives its neighbours
    where the reach-shell test had not offered them (``run_stroke``: each run's stroke, as
    :func:`assign_runs` takes it; default every run its own), so a chain of runs can stay on
    one state (:data:`FILL_ROUNDS`).
    Returns the base, the hanger states ``(angle_deg, lift_mm)``, the share of each run every
    state runs ``(A, R)`` (for :func:`assign_runs`) and the share of thinned poses run."""
    timing = timing.per_stroke_view(program)  # placement thins strokes; it times them whole
    d = program.poses[:, 3:6]
    nozzles = program.poses[:, :3] - cfg.standoff_mm * d
    pts = nozzles if mesh is None else np.vstack([nozzles, np.asarray(mesh.vertices)])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    swept = float(np.max(np.linalg.norm(pts[:, :2] - hanger.axis()[:2], axis=1)))
    degs = [360.0 * k / angles for k in range(angles)]
    thin = thin_program(program, cfg.placement_poses)
    shell = _shell(robot)
    flanges = thin.poses[:, :3] - (cfg.standoff_mm + cfg.gun_axial_mm) * thin.poses[:, 3:6]
    cands = hanger_bases(robot, lo, hi, swept, hanger)

    def ranked(first: int) -> np.ndarray:
        """Indices ``first:`` of ``cands``, best reach-shell proxy first (at most the full
        checks' number)."""
        proxy = []
        for c in cands[first:]:
            per = [
                _proxy(robot, hanger.station_base(c, a), flanges, thin.poses[:, 3:6], shell)
                for a in degs
            ]
            ok = np.array(per).astype(float)  # (A, M)
            by_run = np.array([np.bincount(thin.stroke_index, o, thin.num_strokes) for o in ok])
            proxy.append(float(by_run.max(axis=0).sum()))
        return first + np.argsort(-np.array(proxy), kind="stable")[:HANGER_FULL_CHECKS]

    order = ranked(0)
    best: tuple[float, int, np.ndarray] = (
        -1.0,
        int(order[0]),
        np.zeros((angles, thin.num_strokes)),
    )

    def check(order: np.ndarray) -> None:
        nonlocal best
        for ci in order:
            share = run_shares(
                robot, thin, [hanger.station_base(cands[ci], a) for a in degs], timing,
                collider, cfg,
            )  # fmt: skip
            score = float(np.sum(share.max(axis=0) * thin.stroke_lengths) / thin.num_poses)
            log.debug("hanger base %s: %.1f %%", cands[ci], 100 * score)
            if score > best[0] + 1e-9:
                best = (score, int(ci), share)

    check(order)
    if best[0] < HANGER_RETRY_SCORE:
        radius = float(np.median(np.linalg.norm(nozzles[:, :2] - hanger.axis()[:2], axis=1)))
        comfort = comfort_distances_mm(robot, swept, radius)
        if comfort:
            n = len(cands)
            cands = cands + hanger_bases(robot, lo, hi, swept, hanger, comfort)
            log.debug("hanger: %.1f %% run; trying bases further out", 100 * best[0])
            check(ranked(n))
    score, ci, share = best
    states = [(a, 0.0) for a in degs]
    # A gun pointing up needs its nozzle well above the robot's base, one pointing down well
    # below the shoulder's reach: hoist the part for its bottom, lower it for its top.
    lifts = []
    if np.any(program.poses[:, 5] > 0.5):
        lifts.append(cands[ci].z_mm - (lo[2] - nozzle_height_mm(robot, up=True)))
    if np.any(program.poses[:, 5] < -0.5):
        lifts.append(cands[ci].z_mm - (hi[2] - nozzle_height_mm(robot, up=False)))
        lifts.append(cands[ci].z_mm - (hi[2] - nozzle_height_mm(robot, up=False, pct=50)))
    for lift in lifts:
        if abs(lift) > 150.0:
            states += [(a, float(round(lift))) for a in degs]
    if len(states) > len(degs) or (
        program.num_poses > thin.num_poses and cfg.assign_poses > thin.num_poses
    ):
        # Each run's state from a finer copy: runs are short, the placement copy is coarse.
        # Only the states the reach-shell test finds promising for a run are solved for it.
        fine = thin_program(program, cfg.assign_poses)
        bases = [hanger.station_base(cands[ci], a, h) for a, h in states]
        fl = fine.poses[:, :3] - (cfg.standoff_mm + cfg.gun_axial_mm) * fine.poses[:, 3:6]
        prox = np.array(
            [
                np.bincount(
                    fine.stroke_index,
                    _proxy(robot, b, fl, fine.poses[:, 3:6], shell).astype(float),
                    fine.num_strokes,
                )
                / fine.stroke_lengths
                for b in bases
            ]
        )
        rank = np.argsort(np.argsort(-prox, axis=0, kind="stable"), axis=0)
        allowed = (rank < 3) | (prox >= 0.8 * prox.max(axis=0, keepdims=True))
        share = run_shares(robot, fine, bases, timing, collider, cfg, allowed)
        stroke = np.arange(fine.num_strokes) if run_stroke is None else run_stroke
        change = change_seconds(states, hanger.speed_deg_s, hanger.lift_speed_mm_s)
        for _ in range(FILL_ROUNDS):
            assign = assign_runs(share, fine.stroke_lengths, stroke, change, cfg.switch_s)
            want = np.zeros_like(allowed)
            r = np.arange(1, fine.num_strokes)
            want[assign[r - 1], r] = True  # the previous run's state for each run
            want[assign[r], r - 1] = True  # and the next run's
            want &= ~allowed
            if not want.any():
                break
            share = np.maximum(share, run_shares(robot, fine, bases, timing, collider, cfg, want))
            allowed |= want
            log.debug("hanger: %d runs also solved from a neighbour's state", int(want.sum()))
        score = float(np.sum(share.max(axis=0) * fine.stroke_lengths) / fine.num_poses)
    log.info(
        "hanger: base %s, %d states, %.1f %% of the thinned poses run", cands[ci], len(states),
        100 * score,
    )  # fmt: skip
    return cands[ci], states, share, score


def nozzle_height_mm(robot: RobotModel, up: bool, pct: float | None = None) -> float:
    """A comfortable nozzle height above the base for a gun pointing up (``up``) or down, at
    a distance, over sampled configurations with the gun within 25° of that
    direction and the nozzle beyond 0.45 reach from the first axis: percentile ``pct`` of their
    heights (default: the lower quartile up, the upper one down; sampled once per model).
    Pointing up, the wrist and the gun sit below the nozzle, so a bottom face needs the part
    well above the robot; pointing down, a top face needs it low enough."""
    pct = (25.0 if up else 75.0) if pct is None else pct
    key = f"_nozzle_{'up' if up else 'down'}"
    cached = getattr(robot, key, None)
    if cached is not None:
        return float(np.percentile(cached, pct)) if len(cached) >= 10 else 0.0
    rng = np.random.default_rng(2)
    far = 0.45 * robot.reach_mm()
    arm = 1 if robot.track_mm is not None else 0
    sign = 1.0 if up else -1.0
    heights = []
    for _ in range(6000):
        q = rng.uniform(robot.lower, robot.upper)
        p, z = robot.tcp(q)
        o = robot.origins_mm(q)[arm]
        if sign * z[2] > 0.9 and math.hypot(p[0] - o[0], p[1] - o[1]) > far:
            heights.append(float(p[2]))
    setattr(robot, key, np.array(heights))
    return float(np.percentile(heights, pct)) if len(heights) >= 10 else 0.0
