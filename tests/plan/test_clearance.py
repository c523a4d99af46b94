"""Nozzle clearance: exact surface distance, poses refused or tilted away, plans that keep clear."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import trimesh

from paintnet.program import Program
from paintnet.sim import SprayParams, prepare_surface


def _slab(lo, hi) -> trimesh.Trimesh:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return trimesh.creation.box(hi - lo, trimesh.transformations.translation_matrix((lo + hi) / 2))


def _cell(gap_mm: float = 560.0) -> trimesh.Trimesh:
    """A floor with two walls ``gap_mm`` apart (inner faces at x = ±gap/2), boxes overlapping
    at the joints as the generator builds shelves (not one closed solid)."""
    h = gap_mm / 2
    parts = [
        _slab((-h - 20, -200, -20), (h + 20, 200, 0)),
        _slab((-h - 20, -200, 0), (-h, 200, 400)),
        _slab((h, -200, 0), (h + 20, 200, 400)),
    ]
    return trimesh.util.concatenate(parts)


def _slow_distance(vertices, faces, points):
    """Closest point on every triangle for every point; the least distance (obvious, slow)."""
    tri = vertices[faces]
    out = []
    for p in points:
        q = trimesh.triangles.closest_point(tri, np.repeat(p[None], len(tri), 0))
        out.append(np.linalg.norm(q - p, axis=1).min())
    return np.array(out)


@pytest.mark.parametrize("subdivided", [False, True])
def test_surface_distance_equals_the_slow_distance(subdivided, rng):
    from paintnet.geometry.distance import SurfaceDistance

    mesh = _cell()
    if subdivided:
        s = prepare_surface(mesh, SprayParams(max_edge_mm=40.0))
        v, f = s.vertices, s.faces
    else:  # few, large triangles: the nearest vertex says little
        v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    pts = rng.uniform([-350, -250, -80], [350, 250, 450], (150, 3))
    slow = _slow_distance(v, f, pts)
    sd = SurfaceDistance(v, f)
    fast = sd.distance(pts, 80.0)
    near = slow < 80.0
    np.testing.assert_allclose(fast[near], slow[near], atol=1e-6)
    assert np.isinf(fast[~near]).all() and near.sum() > 20 and (~near).sum() > 20
    for r in (10.0, 60.0, 150.0):
        assert (sd.near(pts, r) == (slow < r)).all()


def _check(mesh, **cfg):
    from paintnet.plan.clearance import ClearanceConfig, PoseCheck

    surface = prepare_surface(mesh, SprayParams())
    return PoseCheck(surface, mesh, 120.0, ClearanceConfig(**cfg))


def test_a_pose_whose_nozzle_would_sit_against_the_opposite_wall_is_refused():
    narrow = _check(_cell(gap_mm=130.0), tool_line=False)
    wide = _check(_cell(gap_mm=300.0), tool_line=False)
    down = np.array([[1.0, 0.0, 0.0]])  # sprays the right wall's inner face along its normal
    for chk, gap in ((narrow, 130.0), (wide, 300.0)):
        p = np.array([[gap / 2, 0.0, 200.0]])  # nozzle 120 mm back: 10 / 180 mm from the left wall
        assert chk.segment_clear(p, down).all()  # the standoff alone is free in both
        assert chk.clear(p, down).tolist() == [gap > 250]
    d, ok = narrow.first_clear(np.array([[65.0, 0.0, 200.0]]), down, [down], down)
    assert not ok.any()  # nowhere to lean within 30°: dropped


def test_a_pose_in_an_inside_corner_is_tilted_away_and_clear():
    mesh = _cell()
    chk = _check(mesh, tool_line=False)
    p = np.array([[260.0, 30.0, 0.0]])  # on the floor, 20 mm from the right wall
    down = np.array([[0.0, 0.0, -1.0]])
    assert chk.segment_clear(p, down).all() and not chk.clear(p, down).any()
    d, ok = chk.first_clear(p, down, [down], down)
    assert ok.all()
    tilt = math.degrees(math.acos(float(-d[0, 2])))
    assert 1.0 < tilt <= 30.0 + 1e-6
    nozzle = p - 120.0 * d
    assert nozzle[0, 0] < 260.0  # leaned out of the corner
    s = chk.surface
    assert _slow_distance(s.vertices, s.faces, nozzle)[0] >= 60.0


def test_the_gun_body_is_checked_when_asked():
    mesh = _cell()
    p = np.array([[230.0, 0.0, 0.0]])  # 50 mm from the right wall, sprayed straight down
    down = np.array([[0.0, 0.0, -1.0]])
    assert _check(mesh, nozzle_clearance_mm=30.0, tool_line=False).clear(p, down).all()
    assert (
        not _check(
            mesh, nozzle_clearance_mm=30.0, gun_length_mm=300.0, gun_radius_mm=60.0, tool_line=False
        )
        .clear(p, down)
        .any()
    )


def test_the_tool_line_is_cleared_by_leaning_out_by_the_least_tilt():
    """A horizontal pose on a cell's inner wall has the nozzle clear but the gun and forearm in
    line behind it run through the opposite wall: refused, then leaned out (over the walls'
    top or out past their ends) by the least tilt of the grid that clears the tool line, as a
    slow search over the same grid finds it; the chosen pose is clear by the exact test."""
    from paintnet.plan.clearance import LEAN_AZIMUTHS, LEAN_STEP_DEG
    from paintnet.robot.tool import ToolClearance

    mesh = _cell(gap_mm=300.0)
    chk = _check(mesh)
    p = np.array([[150.0, 0.0, 200.0], [150.0, 120.0, 300.0], [-150.0, -50.0, 250.0]])
    inward = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    assert _check(mesh, tool_line=False).clear(p, inward).all()  # the nozzle alone is clear
    assert not chk.clear(p, inward).any()
    d, ok = chk.first_clear(p, inward, [inward], inward)
    assert ok.all()
    exact = ToolClearance(mesh)
    assert not exact.hits(np.concatenate([p, d], axis=1), 0.0, exact=True).any()
    tilt = np.degrees(np.arccos(np.clip(np.sum(d * inward, axis=1), -1, 1)))
    for i in range(len(p)):  # the slow search: every grid tilt and azimuth, least tilt first
        e1 = np.cross(inward[i], [0.0, 0.0, 1.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(inward[i], e1)
        least = None
        for deg in np.arange(LEAN_STEP_DEG, 70.0 + 1e-9, LEAN_STEP_DEG):
            for k in range(LEAN_AZIMUTHS):
                a = 2 * math.pi * k / LEAN_AZIMUTHS
                t = math.radians(deg)
                cand = math.cos(t) * inward[i] + math.sin(t) * (math.cos(a) * e1 + math.sin(a) * e2)
                if chk.clear(p[i : i + 1], cand[None]).all():
                    least = deg
                    break
            if least is not None:
                break
        assert least is not None and abs(tilt[i] - least) < 1e-6
    assert tilt.max() > 30.0  # beyond the nozzle-only cone


def test_without_lean_out_room_the_pose_is_dropped():
    mesh = _cell(gap_mm=300.0)
    p = np.array([[150.0, 0.0, 200.0]])
    inward = np.array([[1.0, 0.0, 0.0]])
    d, ok = _check(mesh, lean_max_deg=20.0).first_clear(p, inward, [inward], inward)
    assert not ok.any()


def _nozzle_distance(mesh, program):
    nozzles = program.poses[:, :3] - 120.0 * program.poses[:, 3:]
    _, dist, _ = trimesh.proximity.closest_point(mesh, nozzles)
    return dist


def _plan(mesh, clearance_mm: float, sketch=None, tool_line: bool = True):
    from paintnet.plan.clearance import ClearanceConfig
    from paintnet.plan.pipeline import PlanConfig, plan_part

    cfg = PlanConfig(
        use_sketch=sketch is not None,
        baseline=False,
        clearance=ClearanceConfig(nozzle_clearance_mm=clearance_mm, tool_line=tool_line),
    )
    return plan_part(mesh, sketch=sketch, cfg=cfg, params=SprayParams(max_edge_mm=40.0))


def test_plan_keeps_every_nozzle_clear_of_a_shelf_cell():
    mesh = _cell(gap_mm=300.0)
    res = _plan(mesh, 60.0)
    assert _nozzle_distance(mesh, res.program).min() >= 60.0 - 1e-6
    assert res.metrics["final"]["paintable_above_target_percent"] >= 99.0
    # without it (and without the tool line, which keeps the nozzle clear too), passes run on
    # past the walls' ends with their nozzles grazing the floor
    assert _nozzle_distance(mesh, _plan(mesh, 0.0, tool_line=False).program).min() < 10.0


def _top_face_sketch(rng):
    """Five nearly straight strokes 5-15 mm above the +z face of the box, 70 mm apart, spraying
    nearly straight down: as good as added passes there, so the programme keeps them."""
    strokes = []
    for k in range(5):
        x = np.linspace(-250, 250, 30)
        y = np.full_like(x, -140 + 70 * k) + rng.normal(0, 3, len(x))
        z = 120 + rng.uniform(5, 15, len(x))
        d = np.stack(
            [rng.normal(0, 0.05, len(x)), rng.normal(0, 0.05, len(x)), -np.ones(len(x))], 1
        )
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        strokes.append(np.concatenate([np.stack([x, y, z], 1), d], 1))
    return Program.from_strokes(strokes)


def test_a_convex_part_plans_as_without_the_clearance(rng):
    box = trimesh.creation.box((500.0, 360.0, 240.0))
    sketch = _top_face_sketch(rng)
    on, off = _plan(box, 60.0, sketch), _plan(box, 0.0, sketch)
    assert on.info["strokes"]["kept_from_sketch"] >= 1
    np.testing.assert_array_equal(on.program.poses, off.program.poses)
    assert on.timing.to_dict() == off.timing.to_dict()
    assert _nozzle_distance(box, on.program).min() >= 120.0 * math.cos(math.radians(30)) - 1.0


def test_cli_plan_takes_the_clearance_and_records_it(tmp_path):
    from paintnet.cli import main
    from paintnet.io.trajectory import read_trajectory

    mesh = tmp_path / "cell.obj"
    _cell(gap_mm=300.0).export(mesh)
    out = tmp_path / "plan"
    argv = ["plan", "--mesh", str(mesh), "--out", str(out), "--no-sketch", "--no-report",
            "--no-baseline", "--no-progress", "--nozzle-clearance-mm", "70"]  # fmt: skip
    assert main(argv) == 0
    plan = json.loads((out / "plan.json").read_text())
    clearance = plan["config"]["clearance"]
    assert clearance["nozzle_clearance_mm"] == 70.0 and clearance["gun_length_mm"] == 0.0
    assert (
        _nozzle_distance(_cell(gap_mm=300.0), read_trajectory(out / "trajectory.txt")).min() >= 69.5
    )
