"""``paintnet plan`` as a library call: predict → join → refine → complete → order → timing.

:func:`plan_part` turns a part (and a trained run, or a sketch program already in hand) into a
program that paints the whole part, and scores the sketch, the plan and (optionally) the raster
baseline on the same simulator. :func:`paintnet.plan.report.write_plan` writes it to disk.

Stages (each can be switched off for ablations, :class:`PlanConfig`):

1. *sketch*: the run's segments joined into strokes by τ (:func:`paintnet.predict.joined_program`);
2. *refine*: surface-true strokes (:mod:`paintnet.plan.refine`);
3. *complete*: added passes and per-stroke speeds (:mod:`paintnet.plan.complete`);
4. *order*: the sketch's strokes in its own order, added passes inserted where they cost the
   least air time (:func:`paintnet.plan.order.insert_tour`; no sketch: a short tour);
5. *timing*: ``Timing.per_pose_speed`` (speeds vary along a stroke) with air moves at
   ``air_speed_mm_s``;
6. *cell* (``cfg.cell``, off by default): the program checked on the robot cell; while poses
   fail, they are blocked and stages 2-5 run again (:mod:`paintnet.plan.cell`).

The final figures are computed on the program as read back from its ``trajectory.txt`` text, so
``paintnet simulate`` on the written files reproduces them.
"""

from __future__ import annotations

import logging
import math
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from paintnet.config_keys import JsonConfig
from paintnet.conventions import AIR_SPEED_MM_S
from paintnet.errors import InputError
from paintnet.geometry.poses import unit_rows
from paintnet.plan.cell import CellConfig
from paintnet.plan.clearance import ClearanceConfig, PoseCheck
from paintnet.plan.complete import CompleteConfig, Completion, complete_coverage, retime
from paintnet.plan.film import FilmOperator
from paintnet.plan.join import Chain, join_strokes
from paintnet.plan.keepout import KeepOut
from paintnet.plan.order import insert_tour
from paintnet.plan.refine import RefineConfig, refine_program
from paintnet.program import Program, Timing

log = logging.getLogger(__name__)

Progress = Callable[[str], None]

STAGES = ("predict", "refine", "complete", "order", "simulate", "baseline")


@dataclass(frozen=True)
class PlanConfig(JsonConfig):
    """Everything :func:`plan_part` does; saved in ``plan.json``."""

    CONFIG_NAME = "plan config"

    tau: float = 0.15
    refine: RefineConfig = field(default_factory=RefineConfig)
    complete: CompleteConfig = field(default_factory=CompleteConfig)
    clearance: ClearanceConfig = field(default_factory=ClearanceConfig)
    """How far every refined pose and added pass keeps the nozzle from the part
    (:mod:`paintnet.plan.clearance`)."""
    air_speed_mm_s: float = AIR_SPEED_MM_S
    use_sketch: bool = True
    do_refine: bool = True
    do_complete: bool = True
    do_order: bool = True
    do_join: bool = True
    """Join added passes into serpentines and onto the sketch strokes they continue
    (:mod:`paintnet.plan.join`)."""
    join_gap_factor: float = 3.0
    """Largest gap joined, in added-pass band spacings (210 mm): on a held-out window with the
    30-minute windows model 3.0 gave 55 strokes where 1.5 gave 73, at film CV 0.199 vs 0.204
    (docs/PLANNING.md); the joined strokes are re-timed, so a longer connection's paint is
    counted."""
    baseline: bool = True
    cell: CellConfig = field(default_factory=CellConfig)
    """The robot cell the program is checked on and fixed for in the loop
    (:mod:`paintnet.plan.cell`); off by default: Pinocchio is an optional extra and a check
    takes minutes on a large program."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.air_speed_mm_s) and self.air_speed_mm_s > 0):
            raise InputError(f"air speed must be > 0 mm/s, got {self.air_speed_mm_s!r}")

    @property
    def target_film_um(self) -> float:
        return self.complete.target_film_um


@dataclass(eq=False)
class PlanResult:
    """The final program and timing, the sketch, what each stage did and every figure."""

    program: Program
    timing: Timing
    sketch: Program
    refined: Program
    added: np.ndarray
    """``(S,)`` bool per final stroke: added by completion."""
    source_ids: np.ndarray
    """``(S,)`` sketch stroke id each final stroke came from (-1: added passes only)."""
    pose_from_sketch: np.ndarray
    """``(N,)`` bool per final pose: a pose of the (edited) sketch, not of an added pass or a
    joining turn."""
    metrics: dict[str, Any]
    """``sketch``, ``final`` (simulator metrics), ``raster`` (when run), ``stages`` (ablation)."""
    seconds: dict[str, float]
    info: dict[str, Any]
    surface: Any = None
    films: dict[str, np.ndarray] = field(default_factory=dict)
    baseline: Program | None = None
    reach: Any = None
    """The cell check of the final program (:class:`paintnet.robot.ReachReport`), when run."""
    robot: Any = None
    """The cell's robot (:class:`paintnet.robot.RobotModel`), when the cell check ran."""


class SketchHint:
    """What the learned strokes suggest near a patch: travel direction (call) and tilt (``aim``).

    Built from the refined sketch's poses (deposit points, unit tangents, spray directions).
    Only poses within ``radius_mm`` that spray roughly into the surface there (within 45° of its
    inward normal) count, so strokes on other faces do not steer a patch. ``learned`` marks the
    poses whose direction is the network's own (:func:`paintnet.plan.refine.refine_program`);
    only those give the tilt: a pose the refine stage pulled to the edge of the cone (one aimed
    at another face, e.g. a window's reveal, that snapped onto the frame's face) carries the
    cone's limit, not a learned tilt (window 0009: a 30° tilt on the frame face beside the
    reveal, docs/PLANNING.md).
    """

    def __init__(
        self,
        points: np.ndarray,
        tangents: np.ndarray,
        dirs: np.ndarray,
        radius_mm: float,
        max_tilt_deg: float,
        min_samples: int = 5,
        learned: np.ndarray | None = None,
    ):
        from scipy.spatial import cKDTree

        self.P, self.T, self.D = points, tangents, dirs
        self.tree = cKDTree(points)
        mask = np.ones(len(points), dtype=bool) if learned is None else np.asarray(learned)
        self.D_aim = dirs[mask]
        self.aim_tree = cKDTree(points[mask]) if mask.any() else None
        self.radius_mm = radius_mm
        self.max_tilt = math.radians(max_tilt_deg)
        self.min_samples = min_samples
        self._cos45 = math.cos(math.radians(45.0))

    def __call__(self, points: np.ndarray, normal: np.ndarray) -> np.ndarray | None:
        """Dominant travel direction over a patch: the main axis of the structure tensor of the
        nearby tangents projected on the patch plane (sign-free), if clearly dominant
        (eigenvalue ratio ≥ 2); else None."""
        near = self.tree.query_ball_point(points, self.radius_mm)
        idx = np.unique(np.concatenate([np.asarray(x, dtype=np.int64) for x in near]))
        if len(idx) < self.min_samples:
            return None
        idx = idx[self.D[idx] @ -normal > self._cos45]
        if len(idx) < self.min_samples:
            return None
        t = self.T[idx] - np.outer(self.T[idx] @ normal, normal)
        w, v = np.linalg.eigh(t.T @ t)
        if w[-1] < 2.0 * max(w[-2], 1e-12):
            return None
        return v[:, -1]

    def aim(self, points: np.ndarray, inward: np.ndarray) -> np.ndarray:
        """``(n, 3)`` spray directions for pass poses at ``points``: the mean direction of the
        nearby learned poses spraying into the surface there, held within the refine cone of
        ``inward``; ``inward`` itself where no learned pose is near. Experts tilt the gun on
        reveals and edges (PCD weighs directions: docs/PLANNING.md)."""
        from paintnet.plan.refine import limit_tilt

        out = np.array(inward, dtype=np.float64, copy=True)
        if self.aim_tree is None:
            return out
        for i, nb in enumerate(self.aim_tree.query_ball_point(points, self.radius_mm)):
            if len(nb) < self.min_samples:
                continue
            d = self.D_aim[nb]
            d = d[d @ inward[i] > self._cos45]
            if len(d) >= self.min_samples:
                out[i] = d.mean(axis=0)
        return limit_tilt(out, inward, self.max_tilt)


def travel_hint(
    program: Program,
    radius_mm: float,
    max_tilt_deg: float = 30.0,
    min_samples: int = 5,
    learned: np.ndarray | None = None,
) -> SketchHint | None:
    """The :class:`SketchHint` of a program's strokes (None for a program without strokes);
    ``learned``: ``(P,)`` bool per pose, the poses whose direction may give the tilt."""
    pts, tans, dirs, keep = [], [], [], []
    mask = np.ones(program.num_poses, dtype=bool) if learned is None else np.asarray(learned)
    start = 0
    for s in program.strokes():
        stop = start + len(s)
        if len(s) >= 2:
            pts.append(s[:, :3])
            tans.append(unit_rows(np.gradient(s[:, :3], axis=0)))
            dirs.append(unit_rows(s[:, 3:]))
            keep.append(mask[start:stop])
        start = stop
    if not pts:
        return None
    return SketchHint(
        np.concatenate(pts), np.concatenate(tans), np.concatenate(dirs), radius_mm,
        max_tilt_deg, min_samples, np.concatenate(keep),
    )  # fmt: skip


def _round_trip(program: Program) -> Program:
    """The program as ``trajectory.txt`` stores it (what a replay reads)."""
    from paintnet.io.trajectory import read_trajectory, write_trajectory

    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "trajectory.txt"
        write_trajectory(f, program)
        return read_trajectory(f)


def _metrics_subset(m: dict[str, Any], timing: Timing, program: Program) -> dict[str, Any]:
    out = dict(m)
    out["cycle_time_s"] = timing.cycle_time_s(program)
    out["air_time_s"] = timing.air_time_s(program)
    out["strokes"] = program.num_strokes
    return out


def plan_part(
    mesh,  # trimesh.Trimesh in mm
    run=None,  # paintnet.predict.LoadedRun
    name: str = "part",
    cfg: PlanConfig | None = None,
    params=None,  # paintnet.sim.SprayParams
    keepout: KeepOut | None = None,
    reference: Program | None = None,
    reference_timing: Timing | None = None,
    sketch: Program | None = None,
    progress: Progress | None = None,
) -> PlanResult:
    """Plan one part (module docstring). Give ``run`` (a loaded model) or ``sketch``.

    ``reference``: the expert program, for PC; ``params``: the simulator's spray parameters
    (their ``target_film_um`` is replaced by the config's).
    """
    from paintnet.planners.slicing import principal_axes
    from paintnet.sim import SprayParams, paintable_mask, prepare_surface, simulate_part

    cfg = cfg or PlanConfig()
    params = replace(params or SprayParams(), target_film_um=cfg.target_film_um)
    say = progress or (lambda m: log.info("%s", m))
    seconds: dict[str, float] = {}
    t = time.perf_counter()
    info: dict[str, Any] = {"name": name}

    def lap(stage: str) -> None:
        nonlocal t
        now = time.perf_counter()
        seconds[stage] = seconds.get(stage, 0.0) + now - t
        t = now

    # 1. the learned sketch
    if sketch is None and run is not None and cfg.use_sketch:
        from paintnet.predict import joined_program, predict_loaded_mesh

        pred = predict_loaded_mesh(run, mesh, name)
        sketch = joined_program(pred, run, cfg.tau)
        info["predicted_segments"] = int(pred.segments.shape[0])
        info["pcd_num_poses"] = int(run.config.data.traj_points)  # the run's L, for `style`
        say(
            f"predict: {info['predicted_segments']} segments joined into {sketch.num_strokes} strokes"
        )
    sketch = sketch if (sketch is not None and cfg.use_sketch) else Program.empty()
    surface = prepare_surface(mesh, params)
    paintable = paintable_mask(surface, params.standoff_mm)
    if not paintable.any():
        raise InputError(
            "the mesh has no paintable surface (no vertex where a gun fits at standoff)"
        )
    ko = keepout.vertex_mask(surface, mesh) if keepout is not None else np.zeros_like(paintable)
    forbidden = keepout.forbidden(mesh) if keepout is not None else None
    targets = paintable & ~ko
    if not targets.any():
        raise InputError("the keep-out zones cover all of the paintable surface")
    check = PoseCheck(surface, mesh, params.standoff_mm, cfg.clearance, cfg.refine.max_tilt_deg)
    lap("predict")

    _, axes, _ = principal_axes(mesh)
    operator = FilmOperator(surface, params)
    cell = cfg.cell
    model = None
    if cell.active:
        from paintnet.plan.cell import check_fits, robot_model

        model = robot_model(cell)  # fails in one line before any work without the robot extra
        check_fits(mesh, model, name)
    rounds: list[dict[str, Any]] = []
    best: tuple[float, _Edited, Any] | None = None
    for rnd in range(1 + (cell.rounds if cell.active else 0)):
        ed = _edit_and_complete(
            sketch, mesh, surface, paintable, targets, ko, forbidden, params, cfg, check,
            operator, axes, say, lap,
        )  # fmt: skip
        if not cell.active:
            best = (100.0, ed, None)
            break
        from paintnet.plan.cell import check_cell, failed_poses, thin_for_check

        thin, thin_timing, index = thin_for_check(ed.program, ed.timing, cell.loop_max_poses)
        rep, positioner, stations = check_cell(thin, thin_timing, mesh, cell, model)
        bad = failed_poses(rep)
        share = 100.0 - 100.0 * float(bad.mean())
        if share >= cell.goal_percent and len(index) < ed.program.num_poses:
            # confirmed on every pose: a thinned check seeds the joints differently and can
            # miss a stretch the full program fails (an expert shelf: 100 % thinned, 99.0 %)
            lap("cell")
            rep, positioner, stations = check_cell(ed.program, ed.timing, mesh, cell, model)
            bad = failed_poses(rep)
            share = 100.0 - 100.0 * float(bad.mean())
            index = np.arange(ed.program.num_poses)
        rounds.append(
            {"round": rnd, "poses": ed.program.num_poses, "checked_poses": int(len(bad)),
             "failed": int(bad.sum()), "reachable_without_collision_percent": round(share, 3),
             "blocked_before": check.num_blocked, "strokes": ed.program.num_strokes}
        )  # fmt: skip
        say(
            f"cell round {rnd}: {share:.2f} % of {len(bad)} checked poses reachable without "
            f"collision ({positioner if positioner != 'none' else 'one robot'}, "
            f"{stations} station(s))"
        )
        lap("cell")
        if best is None or share > best[0]:
            full = len(index) == ed.program.num_poses  # then the check is the final one
            best = (share, ed, (rep, positioner, stations) if full else None)
        if share >= cell.goal_percent or rnd == cell.rounds:
            break
        before = check.num_blocked
        fail = ed.program.poses[index[bad]]
        check.block(fail[:, :3], fail[:, 3:], cell.block_radius_mm, cell.block_angle_deg)
        if check.num_blocked == before:
            break
    assert best is not None
    ed = best[1]
    program, timing, refined, comp = ed.program, ed.timing, ed.refined, ed.comp
    added, src, pose_from_sketch = ed.added, ed.src, ed.pose_from_sketch
    info.update(ed.info)
    rep = None
    if cell.active and model is not None:
        from paintnet.plan.cell import check_cell, failed_poses, follow_joints, summary

        # the final check sees every pose of the written program (what paintnet reach does)
        if best[2] is not None:
            rep, positioner, stations = best[2]
        else:
            rep, positioner, stations = check_cell(program, timing, mesh, cell, model)
            lap("cell")
        if cell.regroup and program.num_strokes > 2:
            from paintnet.plan.cell import regroup, station_groups

            sketchy = ~added
            order, flip = regroup(
                program, np.asarray(timing.pose_speeds_mm_s), sketchy, station_groups(rep),
                cell.switch_s * cfg.air_speed_mm_s, params.standoff_mm,
            )  # fmt: skip
            if not (np.array_equal(order, np.arange(program.num_strokes)) and not flip.any()):
                v_all = np.asarray(timing.pose_speeds_mm_s)
                cuts = program.stroke_starts[1:]
                chains = [
                    Chain(st, v, fs, k)
                    for k, (st, v, fs) in enumerate(
                        zip(program.strokes(), np.split(v_all, cuts),
                            np.split(pose_from_sketch, cuts), strict=True)
                    )
                ]  # fmt: skip
                chains = [
                    chains[k].reversed() if f else chains[k]
                    for k, f in zip(order, flip, strict=True)
                ]
                program2 = _round_trip(Program.from_strokes([c.poses for c in chains]))
                timing2 = Timing.per_pose_speed(
                    np.concatenate([c.speeds for c in chains]).tolist(), cfg.air_speed_mm_s
                )
                rep2, pos2, st2 = check_cell(program2, timing2, mesh, cell, model)
                lap("cell")
                say(
                    f"cell: strokes regrouped by station: robot cycle {rep.cycle_time_s:.1f} s "
                    f"-> {rep2.cycle_time_s:.1f} s"
                )
                if rep2.cycle_time_s < rep.cycle_time_s and failed_poses(rep2).mean() <= (
                    failed_poses(rep).mean()
                ):
                    program, timing, rep, positioner, stations = (
                        program2, timing2, rep2, pos2, st2
                    )  # fmt: skip
                    added, src = added[order], src[order]
                    pose_from_sketch = np.concatenate([c.from_sketch for c in chains])
        if cell.follow_joints:
            speeds, slowed = follow_joints(
                program, np.asarray(timing.pose_speeds_mm_s), rep.joints, model.max_speed,
                cfg.complete.min_speed_mm_s, np.asarray(rep.status) == "wrist_flip",
            )  # fmt: skip
            if slowed:
                timing = Timing.per_pose_speed(speeds.tolist(), cfg.air_speed_mm_s)
                say(f"cell: {slowed} intervals slowed to what the joints can follow")
                rep, positioner, stations = check_cell(program, timing, mesh, cell, model)
                lap("cell")
            info["cell_slowed_intervals"] = slowed
        info["reach"] = summary(rep, positioner, stations)
        info["cell_rounds"] = rounds
        info["robot_cycle_time_s"] = info["reach"]["cycle_time_s"]
        say(f"reach: {rep.summary()}")

    # 5. the simulator's figures: sketch, final (and their films)
    metrics: dict[str, Any] = {}
    films: dict[str, np.ndarray] = {}
    const = Timing.constant_speed(params.gun_speed_mm_s, cfg.air_speed_mm_s)
    if sketch.num_strokes:
        rs = simulate_part(surface, sketch, reference, params, const, reference_timing)
        metrics["sketch"] = _metrics_subset(rs.metrics, const, sketch)
        films["sketch"] = rs.film_um
    else:
        metrics["sketch"] = None
    rf = simulate_part(surface, program, reference, params, timing, reference_timing)
    metrics["final"] = _metrics_subset(rf.metrics, timing, program)
    films["final"] = rf.film_um
    if rf.reference_film_um is not None:
        films["reference"] = rf.reference_film_um
    if ko.any():
        metrics["keep_out"] = keepout_figures(rf.film_um, surface.vertex_areas, ko, targets, params)
    from paintnet.plan.uneven import uneven_regions

    metrics["uneven"] = uneven_regions(surface, rf.film_um, paintable, axes)
    say(
        f"simulate: {metrics['final']['paintable_above_target_percent']:.2f} % of the paintable "
        f"area at >= {params.target_film_um:g} µm, film CV {metrics['final']['film_cv']:.3f}"
    )
    lap("simulate")

    baseline = None
    if cfg.baseline:
        from paintnet.planners import plan_raster

        baseline = plan_raster(mesh)
        if baseline.num_poses:
            rr = simulate_part(surface, baseline, reference, params, const, reference_timing)
            metrics["raster"] = _metrics_subset(rr.metrics, const, baseline)
            films["raster"] = rr.film_um
            say(
                f"baseline: raster {metrics['raster']['paintable_above_target_percent']:.2f} % "
                f"at target, cycle {metrics['raster']['cycle_time_s']:.1f} s"
            )
        lap("baseline")
    a = surface.vertex_areas
    metrics["stages"] = {
        "refined_strokes_only": _stage_coverage(operator, refined, targets, a, params),
        "completion_rounds": comp.rounds,
    }
    info["strokes"] = {
        "sketch": sketch.num_strokes,
        "refined": refined.num_strokes,
        "final": program.num_strokes,
        "kept_from_sketch": int((~added).sum()),
        "added_passes": int(added.sum()),
        "added_passes_before_join": int(comp.added.sum()),
    }
    return PlanResult(
        program, timing, sketch, refined, added, src, pose_from_sketch, metrics, seconds, info,
        surface, films, baseline, rep, model,
    )  # fmt: skip


@dataclass(eq=False)
class _Edited:
    """Stages 2-4 of one round: the ordered program and what each stage did."""

    program: Program
    timing: Timing
    refined: Program
    comp: Completion
    added: np.ndarray
    src: np.ndarray
    pose_from_sketch: np.ndarray
    info: dict[str, Any]


def _edit_and_complete(
    sketch, mesh, surface, paintable, targets, ko, forbidden, params, cfg, check, operator, axes,
    say, lap,
) -> _Edited:  # fmt: skip
    """Refine the sketch, complete the coverage, join, re-time and order (stages 2-4), with
    ``check`` deciding which poses a gun may take (the cell loop blocks more each round)."""
    info: dict[str, Any] = {}
    # 2. surface-true strokes
    if cfg.do_refine and sketch.num_strokes:
        refined, rstats, learned = refine_program(
            sketch, mesh, surface, paintable, params.standoff_mm, cfg.refine, forbidden,
            check.for_sketch(),
        )  # fmt: skip
        info["refine"] = rstats
        say(
            f"refine: {sketch.num_strokes} sketch strokes -> {refined.num_strokes} surface-true "
            f"strokes ({rstats['dropped']} of {rstats['poses_in']} poses dropped)"
        )
    else:
        refined, learned = sketch, None
    lap("refine")

    # 3. completion and speeds
    ccfg = cfg.complete if cfg.do_complete else replace(cfg.complete, rounds=0)
    hint = (
        travel_hint(refined, params.footprint_radius_mm, cfg.refine.max_tilt_deg, learned=learned)
        if refined.num_strokes
        else None
    )
    join = cfg.do_join and cfg.do_complete
    # levelling may spend the time the edited sketch itself takes at the reference speed (an
    # expert's own spray time): the film of a given program is levelled within its own time
    allowance = float(refined.stroke_path_lengths_mm().sum()) / ccfg.ref_speed_mm_s
    comp: Completion = complete_coverage(
        operator,
        refined.strokes(),
        refined.stroke_ids,
        targets,
        axes,
        ccfg,
        hint,
        ko if ko.any() else None,
        forbidden,
        say,
        check=check,
        level_after=not join,
        time_allowance_s=allowance,
    )
    if not comp.strokes:
        raise InputError("the planner found no stroke that paints this part")
    info["complete"] = {
        "rounds": comp.rounds,
        "added_passes": int(comp.added.sum()),
        "convex_edge_passes": int(comp.convex_edge.sum()),
        "level": comp.level.to_dict() if comp.level is not None else None,
    }
    lap("complete")

    # 4. join, order and link
    chains = [
        Chain(np.asarray(st), np.asarray(v), np.full(len(st), not a), k)
        for k, (st, v, a) in enumerate(
            zip(comp.strokes, comp.pose_speeds_mm_s, comp.added, strict=True)
        )
    ]
    if join:
        if len(chains) > 1:
            chains = join_strokes(
                comp.strokes, comp.pose_speeds_mm_s, comp.added, check.clear,
                cfg.join_gap_factor * cfg.complete.spacing_mm, cfg.complete.step_mm,
                cfg.complete.max_speed_mm_s, source_ids=comp.source_ids,
            )  # fmt: skip
            say(f"join: {len(comp.strokes)} strokes -> {len(chains)} (serpentines, continuations)")
        # the joined strokes re-timed as they run (their turns paint too), then levelled
        speeds, _, level = retime(
            operator, [c.poses for c in chains], targets, ccfg, ko if ko.any() else None, say,
            allowance,
        )  # fmt: skip
        for c, v in zip(chains, speeds, strict=True):
            c.speeds = v
        info["complete"]["level"] = level.to_dict() if level is not None else None
    lap("join")
    if cfg.do_order:
        fixed = sum(c.has_sketch for c in chains)
        order, flip = insert_tour([c.poses for c in chains], fixed, params.standoff_mm)
        chains = [
            chains[k].reversed() if f else chains[k] for k, f in zip(order, flip, strict=True)
        ]
    strokes = [c.poses for c in chains]
    speeds = [c.speeds for c in chains]
    added = np.array([not c.has_sketch for c in chains], dtype=bool)
    src = np.array(
        [comp.source_ids[c.first] if c.has_sketch else -1 for c in chains], dtype=np.int64
    )
    pose_from_sketch = (
        np.concatenate([c.from_sketch for c in chains]) if chains else np.zeros(0, dtype=bool)
    )
    program = _round_trip(Program.from_strokes(strokes))  # ids 0..S-1, as written
    timing = Timing.per_pose_speed(np.concatenate(speeds).tolist(), cfg.air_speed_mm_s)
    say(
        f"order: {program.num_strokes} strokes, air moves {timing.air_time_s(program):.1f} s, "
        f"cycle {timing.cycle_time_s(program):.1f} s"
    )
    lap("order")
    return _Edited(program, timing, refined, comp, added, src, pose_from_sketch, info)


def _stage_coverage(
    operator: FilmOperator, program: Program, targets: np.ndarray, areas: np.ndarray, params
) -> float | None:
    """Share of the target area at target with the program at the reference speed (ablation)."""
    if program.num_strokes == 0:
        return None
    film = operator.stroke_films(program).film_um(
        np.full(program.num_strokes, params.gun_speed_mm_s)
    )
    den = float(areas[targets].sum())
    return 100.0 * float(areas[targets & (film >= params.target_film_um)].sum()) / den


def keepout_figures(
    film: np.ndarray, areas: np.ndarray, ko: np.ndarray, targets: np.ndarray, params
) -> dict:
    """How much paint lands on the keep-out zones, and the coverage of the paintable rest."""
    a = areas[ko]
    f = film[ko]
    at = areas[targets]
    return {
        "paintable_outside_above_target_percent": 100.0
        * float(at[film[targets] >= params.target_film_um].sum() / at.sum()),
        "area_mm2": float(a.sum()),
        "painted_area_percent": 100.0 * float(a[f > 1e-8].sum() / a.sum()),
        "above_target_percent": 100.0 * float(a[f >= params.target_film_um].sum() / a.sum()),
        "mean_film_um": float((a * f).sum() / a.sum()),
        "max_film_um": float(f.max()),
    }
