"""paintnet plan: film operator, refine, completion, order, keep-out, pipeline, CLI, replay."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import trimesh

from paintnet.errors import InputError
from paintnet.program import Program, Timing
from paintnet.sim import SprayParams, paintable_mask, simulate_thickness


def _noisy_sketch(rng, n_strokes=4):
    """Wandering strokes floating 10-40 mm above the +z face of the box, tilted."""
    strokes = []
    for k in range(n_strokes):
        x = np.linspace(-200, 200, 30)
        y = np.full_like(x, -120 + 80 * k) + rng.normal(0, 8, len(x))
        z = 120 + rng.uniform(10, 40, len(x))
        d = np.stack([rng.normal(0, 0.4, len(x)), rng.normal(0, 0.4, len(x)), -np.ones(len(x))], 1)
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        strokes.append(np.concatenate([np.stack([x, y, z], 1), d], 1))
    return Program.from_strokes(strokes)


def test_film_operator_equals_simulator_under_per_stroke_speeds(box, surface, rng):
    from paintnet.plan.film import FilmOperator
    from paintnet.planners import RasterConfig, plan_raster

    prog = plan_raster(box, RasterConfig(link_passes=False))
    params = SprayParams()
    sf = FilmOperator(surface, params).stroke_films(prog)
    speeds = rng.uniform(100, 1000, prog.num_strokes)
    slow = simulate_thickness(surface, prog, params, Timing.per_stroke_speed(speeds))
    np.testing.assert_allclose(sf.film_um(speeds), slow, rtol=1e-9, atol=1e-9)
    assert sf.matrix.shape == (surface.num_vertices, prog.num_strokes)


def test_limit_tilt_keeps_directions_inside_the_cone(rng):
    from paintnet.plan.refine import limit_tilt

    d = rng.normal(size=(500, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    inward = np.tile([0.0, 0.0, -1.0], (500, 1))
    out = limit_tilt(d, inward, math.radians(30))
    ang = np.degrees(np.arccos(np.clip((out * inward).sum(1), -1, 1)))
    assert np.allclose(np.linalg.norm(out, axis=1), 1.0)
    assert ang.max() <= 30.0 + 1e-6
    inside = np.degrees(np.arccos(np.clip((d * inward).sum(1), -1, 1))) <= 30
    np.testing.assert_allclose(out[inside], d[inside])


def test_refine_puts_poses_on_the_part_with_a_clear_nozzle(box, surface, rng):
    from paintnet.plan.refine import RefineConfig, nozzle_clear, refine_program

    params = SprayParams()
    paintable = paintable_mask(surface, params.standoff_mm)
    sketch = _noisy_sketch(rng)
    cfg = RefineConfig()
    refined, stats, learned = refine_program(
        sketch, box, surface, paintable, params.standoff_mm, cfg
    )
    assert refined.num_strokes >= 1 and stats["poses_in"] > 0
    p, d = refined.poses[:, :3], refined.poses[:, 3:]
    _, dist, _ = trimesh.proximity.closest_point(box, p)
    assert dist.max() < 1.0  # deposit points on the surface
    assert nozzle_clear(surface.occluder, p, d, params.standoff_mm).all()
    tilt = np.degrees(np.arccos(np.clip(-d[:, 2], -1, 1)))  # all on the +z face
    assert tilt.max() <= cfg.keep_tilt_deg + 2.0  # + the light direction smoothing
    assert (refined.stroke_path_lengths_mm() >= cfg.min_length_mm).all()
    assert set(refined.stroke_ids.tolist()) <= set(sketch.stroke_ids.tolist())


def test_refine_gives_back_a_surface_true_program_pose_for_pose(box, surface):
    """A dense sketch already on the part and clear (an expert's) comes back unchanged: its
    poses, its tilt (45°, outside the 30° cone of added passes) and one stroke per stroke."""
    from paintnet.plan.refine import RefineConfig, refine_program

    params = SprayParams()
    paintable = paintable_mask(surface, params.standoff_mm)
    x = np.arange(-200.0, 200.0, 2.0)
    s45 = math.sqrt(0.5)
    strokes = []
    for y in (-100.0, 0.0, 100.0):
        p = np.stack([x, np.full_like(x, y), np.full_like(x, 120.0)], 1)
        d = np.tile([s45, 0.0, -s45], (len(x), 1))
        strokes.append(np.concatenate([p, d], 1))
    # a serpentine: the second pass runs back after a turn 2 mm a pose (one stroke, a reversal)
    turn = np.tile(strokes[0][-1], (49, 1))
    turn[:, 1] = np.arange(-98.0, 0.0, 2.0)
    serp = np.concatenate([strokes[0], turn, strokes[1][::-1]])
    sketch = Program.from_strokes([serp, strokes[2]])
    refined, stats, learned = refine_program(
        sketch, box, surface, paintable, params.standoff_mm, RefineConfig()
    )
    assert refined.num_strokes == 2 and stats["dropped"] == 0
    assert refined.num_poses == sketch.num_poses
    # the square corners of the turn are rounded by the smoothing (sigma 1.5 poses: 3 mm)
    np.testing.assert_allclose(refined.poses[:, :3], sketch.poses[:, :3], atol=1.5)
    straight = np.abs(refined.poses[:, 1] - np.round(refined.poses[:, 1] / 100) * 100) < 1e-9
    np.testing.assert_allclose(refined.poses[straight], sketch.poses[straight], atol=1e-6)
    assert learned.all()


def test_refine_pulls_a_blocked_tilt_in_only_as_far_as_needed():
    """A tilt whose nozzle would sit inside a wall is pulled towards the normal, to the first
    clear step (not straight onto the normal)."""
    from paintnet.plan.refine import RefineConfig, refine_program
    from paintnet.sim import prepare_surface

    floor = trimesh.creation.box((800.0, 800.0, 20.0))
    wall = trimesh.creation.box((20.0, 800.0, 400.0))
    wall.apply_translation([130.0, 0.0, 210.0])
    part = trimesh.util.concatenate([floor, wall])
    params = SprayParams()
    surf = prepare_surface(part, params)
    paintable = paintable_mask(surf, params.standoff_mm)
    x = np.linspace(-40.0, 40.0, 41)
    p = np.stack([x, np.zeros_like(x), np.full_like(x, 10.0)], 1)
    tilt = math.radians(55.0)  # nozzle 98 mm towards +x: inside the wall at x = 120..140
    d = np.tile([-math.sin(tilt), 0.0, -math.cos(tilt)], (len(x), 1))
    refined, _, learned = refine_program(
        Program.from_strokes([np.concatenate([p, d], 1)]), part, surf, paintable,
        params.standoff_mm, RefineConfig(),
    )  # fmt: skip
    got = np.degrees(np.arccos(np.clip(-refined.poses[:, 5], -1, 1)))
    x_out = refined.poses[:, 0]
    assert refined.num_poses == 41
    free, blocked = x_out < 10.0, x_out > 30.0  # nozzle short of the wall / in it
    assert learned[free].all() and np.allclose(got[free], 55.0, atol=0.5)
    assert not learned[blocked].any()
    assert (got[blocked] > 1.0).all() and (got[blocked] <= 30.0 + 0.5).all()  # still tilted


def test_completion_covers_the_box_within_speed_bounds_and_budget(box, surface):
    from paintnet.plan.complete import CompleteConfig, complete_coverage
    from paintnet.plan.film import FilmOperator
    from paintnet.planners.slicing import principal_axes

    params = SprayParams()
    targets = paintable_mask(surface, params.standoff_mm)
    op = FilmOperator(surface, params)
    axes = principal_axes(box)[1]
    cfg = CompleteConfig()
    comp = complete_coverage(op, [], np.zeros(0, int), targets, axes, cfg)
    a = surface.vertex_areas
    assert comp.added.all() and len(comp.strokes) > 0
    v = np.concatenate(comp.pose_speeds_mm_s)
    assert cfg.min_speed_mm_s - 1e-6 <= v.min() and v.max() <= cfg.max_speed_mm_s + 1e-6
    for s, sv in zip(comp.strokes, comp.pose_speeds_mm_s, strict=True):  # ratio along strokes
        assert len(sv) == len(s)
        r = sv[1:] / sv[:-1]
        assert np.maximum(r, 1 / r).max() <= cfg.speed_ratio * (1 + 1e-6)
    # the simulator agrees with the operator (pieces are sampled on their own: a little
    # rounding at piece joints), and the goal is met
    prog = Program.from_strokes(comp.strokes)
    film = simulate_thickness(surface, prog, params, comp.timing())
    assert np.abs(film - comp.film_um).max() <= 0.02 * cfg.target_film_um
    share = 100 * a[targets & (film >= cfg.target_film_um)].sum() / a[targets].sum()
    assert share >= cfg.coverage_goal_percent
    small = complete_coverage(
        op, [], np.zeros(0, int), targets, axes, CompleteConfig(max_added_passes=3)
    )
    assert 0 < small.added.sum() <= 3


def test_order_tour_is_no_longer_than_the_given_order(rng):
    from paintnet.plan.order import order_tour, tour_length_mm

    strokes = []
    for _ in range(25):
        a = rng.uniform(-500, 500, 3)
        b = a + rng.uniform(-200, 200, 3)
        t = np.linspace(0, 1, 5)[:, None]
        d = np.tile([0.0, 0.0, -1.0], (5, 1))
        strokes.append(np.concatenate([a + t * (b - a), d], 1))
    order, flip = order_tour(strokes)
    assert sorted(order) == list(range(25)) and order[0] == 0
    given = tour_length_mm(strokes, list(range(25)), [False] * 25)
    assert tour_length_mm(strokes, order, flip) < given
    # the timing's own air-move count agrees with the tour length
    prog = Program.from_strokes(
        [strokes[k][::-1] if f else strokes[k] for k, f in zip(order, flip)]
    )
    air = Timing.constant_speed().air_moves_mm(prog).sum()
    assert air == pytest.approx(tour_length_mm(strokes, order, flip))


def test_keepout_file_errors(tmp_path):
    from paintnet.plan.keepout import load_keepout

    f = tmp_path / "ko.json"
    for text, msg in [
        ("", "cannot read"),
        ("{}", "no boxes and no faces"),
        ('{"boxes": []}', "no boxes and no faces"),
        ('{"boxes": [{"min": [0, 0, 0]}]}', "needs numeric"),
        ('{"boxes": [{"min": [1, 1, 1], "max": [0, 0, 0]}]}', "below"),
        ('{"faces": [99]}', "out of range"),
        ('{"zones": []}', "unknown"),
    ]:
        f.write_text(text)
        with pytest.raises(InputError, match=msg) as e:
            load_keepout(f, num_faces=12)
        assert "\n" not in str(e.value) and str(f) in str(e.value)
    with pytest.raises(InputError, match="not found"):
        load_keepout(tmp_path / "missing.json", 12)
    f.write_text('{"boxes": [{"min": [0, 0, 0], "max": [1, 1, 1]}], "faces": [3, 3]}')
    ko = load_keepout(f, 12)
    assert ko.faces.tolist() == [3] and ko.in_boxes(
        np.array([[0.5, 0.5, 0.5], [2, 0, 0]])
    ).tolist() == [True, False]


def test_plan_part_from_a_sketch_with_keepout_and_replay(box, tmp_path, rng):
    from paintnet.io.trajectory import read_trajectory
    from paintnet.plan.keepout import KeepOut
    from paintnet.plan.pipeline import PlanConfig, plan_part
    from paintnet.plan.report import write_plan
    from paintnet.sim import simulate_part

    lo, hi = np.array([-250.0, -180.0, 100.0]), np.array([-150.0, -80.0, 130.0])
    ko = KeepOut(np.stack([lo, hi])[None], np.zeros(0, np.int64))
    cfg = PlanConfig(baseline=False)
    params = SprayParams()
    res = plan_part(box, sketch=_noisy_sketch(rng), cfg=cfg, params=params, keepout=ko)
    final = res.metrics["final"]
    # paint still reaches the zone's rim (the cone is wide); the zone is priced, not forbidden
    assert res.metrics["keep_out"]["paintable_outside_above_target_percent"] >= 95.0
    assert res.metrics["keep_out"]["above_target_percent"] < 5.0
    assert final["paintable_above_target_percent"] >= 90.0
    assert res.info["strokes"]["kept_from_sketch"] >= 1  # the sketch's style survives
    assert not ko.in_boxes(res.program.poses[:, :3]).any()  # no pass aims at the zone
    assert res.metrics["keep_out"]["area_mm2"] > 0
    assert res.metrics["sketch"]["paintable_above_target_percent"] < 50
    payload = write_plan(tmp_path / "out", res, cfg, params, {"mesh": "box"}, ("rapid",))
    plan = json.loads((tmp_path / "out" / "plan.json").read_text())
    assert plan["timing"] == res.timing.to_dict() and payload["files"]["exports"]
    style = plan["style"]  # without the mesh: normalised by the surface's original vertices
    assert 0.0 < style["sketch_time_share"] < 1.0 and style["pcd_to_sketch"] > 0.0
    assert style["strokes"]["total"] == len(plan["strokes"]) == res.program.num_strokes
    # replay: the written trajectory under the plan's timing gives the same figures
    prog = read_trajectory(tmp_path / "out" / "trajectory.txt")
    timing = Timing.from_dict(plan["timing"])
    again = simulate_part(box, prog, params=params, timing=timing).metrics
    for key in ("paintable_above_target_percent", "area_above_target_percent", "film_cv",
                "mean_film_um", "spray_time_s"):  # fmt: skip
        assert again[key] == pytest.approx(plan["final"][key], rel=1e-9, abs=1e-9)
    assert timing.cycle_time_s(prog) == pytest.approx(plan["cycle_time_s"])


def test_plan_refuses_a_mesh_without_paintable_surface():
    from paintnet.plan.pipeline import PlanConfig, plan_part

    inside_out = trimesh.creation.box((60.0, 60.0, 60.0))
    inside_out.invert()  # normals point in: a gun can stand nowhere
    with pytest.raises(InputError, match="no paintable surface"):
        plan_part(inside_out, cfg=PlanConfig(baseline=False))


def test_cli_bad_inputs_one_line(tmp_path, box):
    from paintnet.cli import main

    mesh = tmp_path / "part.obj"
    box.export(mesh)
    ko = tmp_path / "ko.json"
    ko.write_text("{}")
    cases = [
        ["--mesh", str(mesh), "--out", str(tmp_path / "o"), "--checkpoint", str(tmp_path / "nope")],
        ["--mesh", str(mesh), "--out", str(tmp_path / "o"), "--no-sketch", "--keep-out", str(ko)],
    ]
    for argv in cases:  # (no model at all: tests/model/test_shipped.py)
        assert main(["plan", *argv]) == 2
    assert not (tmp_path / "o" / "plan.json").exists()


def test_cli_plans_a_part_without_a_model(tmp_path, box, capsys):
    from paintnet.cli import main

    mesh = tmp_path / "part.obj"
    box.export(mesh)
    out = tmp_path / "plan"
    argv = ["plan", "--mesh", str(mesh), "--out", str(out), "--no-sketch", "--no-report",
            "--no-baseline", "--format", "krl", "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    plan = json.loads((out / "plan.json").read_text())
    assert plan["final"]["paintable_above_target_percent"] >= 99.0
    assert plan["sketch"] is None and plan["added_passes"] == len(plan["strokes"])
    assert (out / "trajectory.txt").is_file() and plan["files"]["exports"]
    assert "plan:" in capsys.readouterr().out


def test_simulate_timing_from_plan_json_replays_the_final_figures(tmp_path, box):
    from paintnet.cli import main

    mesh = tmp_path / "part.obj"
    box.export(mesh)
    out = tmp_path / "plan"
    argv = ["plan", "--mesh", str(mesh), "--out", str(out), "--no-sketch", "--no-report",
            "--no-baseline", "--no-progress", "--target-film-um", "18"]  # fmt: skip
    assert main(argv) == 0
    sim = tmp_path / "sim"
    argv = ["simulate", "--mesh", str(mesh), "--trajectory", str(out / "trajectory.txt"),
            "--timing-from", str(out / "plan.json"), "--target-film-um", "18", "--no-png",
            "--out", str(sim)]  # fmt: skip
    assert main(argv) == 0
    final = json.loads((out / "plan.json").read_text())["final"]
    replay = json.loads((sim / "report.json").read_text())["metrics"]
    for key in ("paintable_above_target_percent", "area_above_target_percent", "film_cv",
                "mean_film_um", "overspray_percent", "spray_time_s"):  # fmt: skip
        assert replay[key] == pytest.approx(final[key], rel=1e-9, abs=1e-9), key


def test_simulate_plan_against_a_reference_runs_the_reference_per_pose(tmp_path, box):
    """A planned program's reference is a plain trajectory: per pose at 4 ms, unless told."""
    from paintnet.cli import main

    mesh = tmp_path / "part.obj"
    box.export(mesh)
    out = tmp_path / "plan"
    argv = ["plan", "--mesh", str(mesh), "--out", str(out), "--no-sketch", "--no-report",
            "--no-baseline", "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    sim = tmp_path / "sim"
    argv = ["simulate", "--mesh", str(mesh), "--trajectory", str(out / "trajectory.txt"),
            "--timing-from", str(out / "plan.json"), "--reference", str(out / "trajectory.txt"),
            "--no-png", "--out", str(sim)]  # fmt: skip
    assert main(argv) == 0
    report = json.loads((sim / "report.json").read_text())
    assert report["timing"] == "per-pose-speed"
    assert report["metrics"]["pc_percent"] is not None
    ref = report["metrics"]["reference"]
    assert ref["timing"] == "per-pose"
    assert ref["seconds_per_pose"] == pytest.approx(0.004)
