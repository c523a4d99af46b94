"""Plane-slicer raster planner: geometry invariants on boxes, concave parts and a sphere."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from paintnet.errors import InputError
from paintnet.planners import RasterConfig, plan_raster, plan_raster_detailed
from paintnet.planners.raster import resample_polyline
from paintnet.planners.slicing import _triangle_moments, plane_offsets, principal_axes
from tests.planners.parts import open_shelf, pocket_box

BOX_MM = np.array([1000.0, 600.0, 400.0])
STEP_MM = 400.0 * 0.004


def _box(rotation: np.ndarray | None = None) -> trimesh.Trimesh:
    m = trimesh.creation.box(BOX_MM)
    if rotation is not None:
        t = np.eye(4)
        t[:3, :3] = rotation
        m.apply_transform(t)
    return m


def _rotation(seed: int | None) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return np.eye(3) if seed is None else Rotation.random(random_state=seed).as_matrix()


def _stroke_sides(plan) -> np.ndarray:
    """``(S, 3)``: the approach axis of the side each stroke was planned from."""
    return np.array([s["axis"] for s in plan.sides for _ in range(s["strokes"])])


def _check_general(mesh: trimesh.Trimesh, poses: np.ndarray, standoff_mm: float = 120.0) -> None:
    """Deposit points on the surface, unit directions not leaving it, nozzles outside."""
    scale = float(np.linalg.norm(mesh.extents))
    _, dist, tri = trimesh.proximity.closest_point(mesh, poses[:, :3])
    assert dist.max() < 1e-6 * scale
    d = poses[:, 3:]
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-12)
    # Points on an edge may report the neighbouring face (normal ⟂ d): allow 0 there.
    assert np.all(np.einsum("ij,ij->i", d, mesh.face_normals[tri]) < 1e-9)
    assert not mesh.contains(poses[:, :3] - standoff_mm * d).any()


@pytest.mark.parametrize("seed", [None, 3])
def test_box_one_stroke_per_side_on_its_face(seed):
    rot = _rotation(seed)
    mesh = _box(rot)
    plan = plan_raster_detailed(mesh)
    prog = plan.program
    assert [s["strokes"] for s in plan.sides] == [1] * 6
    # Sides are ± the box axes (PCA recovers them under any rotation), longest first.
    np.testing.assert_allclose(np.abs(plan.axes @ rot), np.eye(3), atol=1e-9)
    # Passes: ceil(face width across the passes / 100 mm) per side.
    assert [s["passes"] for s in plan.sides] == [4, 4, 4, 4, 6, 6]
    _check_general(mesh, prog.poses)
    center = mesh.bounds.mean(axis=0)
    for stroke, axis in zip(prog.strokes(), _stroke_sides(plan), strict=True):
        k = int(np.argmax(np.abs(rot.T @ axis)))
        h = 0.5 * BOX_MM[k]
        # every pose of the stroke lies on the face whose outward normal is the side axis ...
        np.testing.assert_allclose((stroke[:, :3] - center) @ axis, h, atol=1e-6 * BOX_MM.max())
        # ... and sprays into it
        np.testing.assert_allclose(stroke[:, 3:] @ axis, -1.0, atol=1e-12)


def test_pass_spacing_on_a_flat_face_matches_config():
    mesh = _box()
    for spacing in (100.0, 75.0):
        cfg = RasterConfig(spacing_mm=spacing, link_passes=False)
        plan = plan_raster_detailed(mesh, cfg)
        axes = _stroke_sides(plan)
        top = [s for s, a in zip(plan.program.strokes(), axes, strict=True) if a[2] > 0.5]
        assert len(top) == int(np.ceil(BOX_MM[1] / spacing))
        y = np.array([s[:, 1].mean() for s in top])
        for s in top:  # a pass on a flat face stays in its plane
            np.testing.assert_allclose(s[:, 1], s[0, 1], atol=1e-9)
        np.testing.assert_allclose(np.diff(np.sort(y)), spacing, atol=1e-9)
        # the outer passes sit at most half a spacing from the face edges
        assert BOX_MM[1] / 2 - np.abs(y).max() <= spacing / 2 + 1e-9


def test_spacing_derived_from_footprint_and_overlap():
    assert RasterConfig().pass_spacing_mm == pytest.approx(100.0)
    assert RasterConfig(overlap=0.25, footprint_radius_mm=80.0).pass_spacing_mm == pytest.approx(
        120.0
    )
    assert RasterConfig(spacing_mm=42.0, overlap=0.9).pass_spacing_mm == 42.0


def test_plane_offsets_centred_and_cover_span():
    v = np.array([-310.0, 290.0])
    off = plane_offsets(v, 100.0)
    assert len(off) == 6
    np.testing.assert_allclose(off.mean(), -10.0)
    np.testing.assert_allclose(np.diff(off), 100.0)
    assert off.min() - v.min() <= 50.0 + 1e-9 and v.max() - off.max() <= 50.0 + 1e-9


def test_zig_zag_consecutive_passes_alternate():
    plan = plan_raster_detailed(_box(), RasterConfig(link_passes=False))
    strokes = plan.program.strokes()
    k = 0
    for side in plan.sides:
        travel = np.array(side["travel"])
        signs = [np.sign((s[-1, :3] - s[0, :3]) @ travel) for s in strokes[k : k + side["strokes"]]]
        assert side["strokes"] == side["passes"]
        assert all(a == -b for a, b in zip(signs[:-1], signs[1:], strict=True))
        k += side["strokes"]


def test_linked_stroke_turns_between_neighbouring_passes():
    """With links, one side's stroke goes pass, turn (one spacing), reversed pass, ..."""
    plan = plan_raster_detailed(_box())
    stroke = plan.program.strokes()[4]  # +e3: the top face, passes along x
    x = stroke[:, 0]
    turns = np.flatnonzero(np.diff(np.sign(np.diff(x[np.abs(np.diff(x, append=x[-1])) > 1e-9]))))
    assert len(turns) >= 5  # 6 passes: at least 5 reversals of the travel direction
    assert np.ptp(stroke[:, 1]) == pytest.approx(500.0)


@pytest.mark.parametrize("speed, dt", [(400.0, 0.004), (250.0, 0.002)])
def test_pose_spacing_is_speed_times_dt(speed, dt):
    prog = plan_raster(_box(), RasterConfig(speed_mm_s=speed, dt_s=dt))
    step = speed * dt
    for s in prog.strokes():
        gaps = np.linalg.norm(np.diff(s[:, :3], axis=0), axis=1)
        assert gaps.max() <= step * (1 + 1e-9)
        # chords only shorten at the turns between passes
        assert np.mean(np.isclose(gaps, step, rtol=1e-9)) > 0.99


def test_resample_polyline_against_dense_walk():
    pts = np.array([[0.0, 0, 0], [10.0, 0, 0], [10.0, 5.0, 0], [10.0, 5.0, 0], [0.0, 5.0, 0]])
    dirs = np.tile([0.0, 0.0, -1.0], (len(pts), 1))
    p, d = resample_polyline(pts, dirs, 1.5)
    s = np.arange(0.0, 25.0 + 1e-12, 1.5)
    # slow obvious version: walk the three legs by arc length
    expect = np.array(
        [[t, 0, 0] if t <= 10 else [10, t - 10, 0] if t <= 15 else [25 - t, 5, 0] for t in s]
    )
    np.testing.assert_allclose(p, expect, atol=1e-12)
    np.testing.assert_allclose(d, np.tile([0.0, 0.0, -1.0], (len(p), 1)), atol=1e-12)


def test_deterministic():
    mesh = pocket_box()
    a, b = plan_raster(mesh), plan_raster(mesh.copy())
    np.testing.assert_array_equal(a.poses, b.poses)
    np.testing.assert_array_equal(a.stroke_index, b.stroke_index)


def test_surface_moments_exact_and_triangulation_independent():
    mesh = _box(_rotation(5))
    mean, cov, area = _triangle_moments(mesh)
    fine = mesh.subdivide().subdivide()
    m2, c2, a2 = _triangle_moments(fine)
    for a, b in ((mean, m2), (cov, c2), (area, a2)):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-6)
    # slow obvious version: many area-uniform surface samples
    pts, _ = trimesh.sample.sample_surface(mesh, 200_000, seed=0)
    np.testing.assert_allclose(cov, np.cov(pts.T), rtol=0.03, atol=0.01 * np.abs(cov).max())


def test_degenerate_pca_falls_back_to_face_normals():
    """A cube's surface covariance is isotropic: the axes come from the normals / frame."""
    _, axes, _ = principal_axes(trimesh.creation.box((500.0, 500.0, 500.0)))
    np.testing.assert_allclose(np.abs(axes), np.eye(3), atol=1e-12)
    # square plate: the two equal in-plane axes still align with its edges
    _, axes, _ = principal_axes(trimesh.creation.box((800.0, 800.0, 20.0)))
    np.testing.assert_allclose(np.abs(axes), np.eye(3), atol=1e-9)
    assert np.linalg.det(axes) == pytest.approx(1.0)


def test_pocket_floor_painted_walls_not():
    mesh = pocket_box()  # pocket |x| < 100, |y| < 80, floor z = -40; block |z| <= 160
    plan = plan_raster_detailed(mesh)
    poses = plan.program.poses
    _check_general(mesh, poses)
    p = poses[:, :3]
    inside = (
        (np.abs(p[:, 0]) < 100 - 1e-6)
        & (np.abs(p[:, 1]) < 80 - 1e-6)
        & (np.abs(p[:, 2]) < 160 - 1e-6)
    )
    assert inside.any(), "the pocket floor is seen from +z and should get passes"
    np.testing.assert_allclose(p[inside, 2], -40.0, atol=1e-6)
    depth = (p[:, 2] > -40 + 1e-6) & (p[:, 2] < 160 - 1e-6)
    walls = depth & (
        (np.isclose(np.abs(p[:, 0]), 100) & (np.abs(p[:, 1]) < 80))
        | (np.isclose(np.abs(p[:, 1]), 80) & (np.abs(p[:, 0]) < 100))
    )
    assert not walls.any(), "pocket walls are parallel to every approach axis"


def test_shelf_compartments_unreached_except_the_back():
    """Boards and side panels hide the compartments' inner faces from all six sides; only the
    back panel is seen through the open front (x in ±260, y from -160 to 120, compartments at
    z in [-200, 0] and [40, 200])."""
    mesh = open_shelf()
    prog = plan_raster(mesh)
    _check_general(mesh, prog.poses)
    x, y, z = prog.poses[:, :3].T
    e = 1e-6
    in_x = np.abs(x) < 260 - e
    in_z = ((z > -200 - e) & (z < e)) | ((z > 40 - e) & (z < 200 + e))
    interior = in_x & in_z & (y > -160 + e) & (y < 120 - e)
    assert not interior.any()
    back = in_x & in_z & np.isclose(y, 120.0)
    assert back.any()
    np.testing.assert_allclose(prog.poses[back, 3:] @ np.array([0.0, 1.0, 0.0]), 1.0, atol=1e-2)


@pytest.mark.parametrize("orientation", ["approach", "normal"])
def test_sphere_poses_valid(orientation):
    mesh = trimesh.creation.icosphere(3, 300.0)
    prog = plan_raster(mesh, RasterConfig(orientation=orientation))
    assert prog.num_strokes > 6
    d = prog.poses[:, 3:]
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-12)
    assert not mesh.contains(prog.poses[:, :3] - 120.0 * d).any()
    # every direction points into the sphere within the tilt limit (+ facets and pass links)
    radial = prog.poses[:, :3] / np.linalg.norm(prog.poses[:, :3], axis=1, keepdims=True)
    assert np.all(np.einsum("ij,ij->i", d, radial) < -np.cos(np.radians(65.0)))


@pytest.mark.parametrize(
    "kwargs",
    [
        {"spacing_mm": 0.0},
        {"overlap": 1.0},
        {"speed_mm_s": -1.0},
        {"dt_s": float("nan")},
        {"max_tilt_deg": 90.0},
        {"sides": "pca7"},
        {"orientation": "sideways"},
        {"face_sides": "both"},
        {"min_length_mm": -1.0},
    ],
)
def test_bad_config_is_input_error(kwargs):
    with pytest.raises(InputError):
        RasterConfig(**kwargs)


def test_config_json_round_trip():
    cfg = RasterConfig(spacing_mm=80.0, sides="pca2", orientation="normal")
    assert RasterConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(InputError):
        RasterConfig.from_dict({"spacing": 1.0})


def test_pca2_paints_only_the_two_largest_faces():
    """noether-like: one mesh normal (the smallest principal axis), both faces of it."""
    plan = plan_raster_detailed(_box(), RasterConfig(sides="pca2"))
    assert [s["name"] for s in plan.sides] == ["+e3", "-e3"]
    np.testing.assert_allclose(np.abs(plan.program.poses[:, 2]), 200.0)


def test_two_sided_ignores_winding_and_paints_open_sheets():
    box = _box()
    flipped = trimesh.Trimesh(box.vertices, box.faces[:, ::-1], process=False)
    a = plan_raster(box)
    for mode in ("auto", "two-sided"):  # auto: closed and inside out -> turned outwards
        np.testing.assert_allclose(
            plan_raster(flipped, RasterConfig(face_sides=mode)).poses, a.poses, atol=1e-9
        )
    assert plan_raster(flipped, RasterConfig(face_sides="as-wound")).num_poses == 0
    # a closed box with one face wound the wrong way is no longer consistent: two-sided
    bad = trimesh.Trimesh(
        box.vertices, np.concatenate([box.faces[:1, ::-1], box.faces[1:]]), process=False
    )
    np.testing.assert_allclose(plan_raster(bad).poses, a.poses, atol=1e-9)
    # an open sheet (one square, no thickness) is painted from both of its sides
    sheet = trimesh.Trimesh(
        [[-300, -200, 0], [300, -200, 0], [300, 200, 0], [-300, 200, 0]], [[0, 1, 2], [0, 2, 3]]
    )
    plan = plan_raster_detailed(sheet)
    z_dirs = np.unique(np.round(plan.program.poses[:, 5], 9))
    np.testing.assert_allclose(z_dirs, [-1.0, 1.0])
    np.testing.assert_allclose(plan.program.poses[:, 2], 0.0, atol=1e-9)


def test_extend_runs_passes_past_the_edges():
    mesh = _box()
    base = plan_raster_detailed(mesh, RasterConfig(link_passes=False))
    ext = plan_raster_detailed(mesh, RasterConfig(link_passes=False, extend_mm=60.0))
    assert [s["strokes"] for s in ext.sides] == [s["strokes"] for s in base.sides]
    for a, b, axis in zip(
        base.program.strokes(), ext.program.strokes(), _stroke_sides(base), strict=True
    ):
        travel = b[-1, :3] - b[0, :3]
        travel /= np.linalg.norm(travel)
        # 60 mm more at each end, along the pass, in the same plane as the pass
        assert np.ptp(b[:, :3] @ travel) == pytest.approx(
            np.ptp(a[:, :3] @ travel) + 120.0, abs=2 * STEP_MM
        )
        np.testing.assert_allclose(b[:, :3] @ axis, a[0, :3] @ axis, atol=1e-6)
    poses = ext.program.poses
    assert (np.abs(poses[:, :3]) > BOX_MM / 2 + 1.0).any()
    assert not mesh.contains(poses[:, :3] - 120.0 * poses[:, 3:]).any()


def test_plan_does_not_depend_on_the_triangulation():
    mesh = _box(_rotation(7))
    a = plan_raster(mesh)
    b = plan_raster(mesh.subdivide().subdivide())
    assert a.num_strokes == b.num_strokes and a.num_poses == b.num_poses
    np.testing.assert_allclose(a.poses, b.poses, atol=1e-6)
