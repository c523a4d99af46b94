"""Every expert pose is one a real gun can be at: the straight gun and the last link are clear.

The check is :class:`paintnet.robot.tool.ToolClearance` (exact distances on a subdivided
copy of the part); it is compared with a slow brute force (trimesh's closest point for every
sphere), with its own fast stricter test, and with the robot module's sampled check
(:func:`paintnet.robot.roll.tool_line_hits`), whose last link it reads without Pinocchio.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from paintnet.robot.collide import PartCollider
from paintnet.robot.roll import tool_line_hits
from paintnet.robot.tool import StraightGun, ToolClearance, tool_spheres
from paintnet.synth import generate_sample

# (category, seed, index): small parts of every category, and the cases the experts had to be
# fixed for: a shelf of low 255 x 230 mm cells 427 mm deep, a 552 mm wide 755 mm deep bin.
PARTS = [
    ("cuboids", 7, 2),
    ("windows", 7, 1),
    ("windows", 21, 0),
    ("shelves", 7, 1),
    ("shelves", 7, 3),
    ("shelves", 21, 7),
    ("containers", 7, 1),
    ("containers", 7, 2),
]


def exact_hits(clearance: ToolClearance, poses: np.ndarray) -> np.ndarray:
    """The exact test where the fast one is unsure (fast clear implies exact clear)."""
    out = clearance.hits(poses, exact=False)
    idx = np.flatnonzero(out)
    out[idx] = clearance.hits(poses[idx], exact=True)
    return out


@pytest.mark.parametrize(("category", "seed", "index"), PARTS)
def test_every_expert_pose_leaves_room_for_the_straight_gun(category, seed, index):
    mesh, program, name = generate_sample(category, seed, index)
    hits = exact_hits(ToolClearance(mesh), program.poses)
    assert not hits.any(), (name, int(hits.sum()), program.poses[hits][:3])


def test_the_check_fails_the_gun_square_to_the_cell_walls():
    """The check can fail: deep in the cells, the fixed loop poses without their lean
    towards the back (the gun straight into the floor, walls or ceiling) mostly collide."""
    mesh, program, _ = generate_sample("shelves", 7, 1)
    p, d = program.poses[:, :3], program.poses[:, 3:6]
    square = d * np.array([1.0, 0.0, 1.0])
    loop = (np.linalg.norm(square, axis=1) > 0.3) & (p[:, 1] - p[:, 1].min() > 150.0)
    square = square[loop] / np.linalg.norm(square[loop], axis=1, keepdims=True)
    clearance = ToolClearance(mesh)
    assert not exact_hits(clearance, program.poses[loop]).any()
    assert exact_hits(clearance, np.concatenate([p[loop], square], axis=1)).mean() > 0.3


def brute_force_hits(mesh, poses: np.ndarray, margin_mm: float) -> np.ndarray:
    centres, rad = tool_spheres(poses, StraightGun.default())
    flat = centres.reshape(-1, 3)
    _, dist, _ = trimesh.proximity.closest_point(mesh, flat)
    near = dist.reshape(centres.shape[:3]) < rad[None, None, :] + margin_mm
    return near.any(axis=(1, 2))


def random_poses_in_a_cell(rng: np.random.Generator, n: int) -> tuple[trimesh.Trimesh, np.ndarray]:
    """A 300 x 260 mm cell, 400 mm deep, open at y<0 (a box with a cavity), and poses on its
    walls with random directions into them."""
    outer = trimesh.creation.box(extents=[400.0, 450.0, 360.0])
    outer.apply_translation([0.0, 225.0 - 0.0, 0.0])
    inner = trimesh.creation.box(extents=[300.0, 400.0, 260.0])
    inner.apply_translation([0.0, 200.0 - 1.0, 0.0])
    mesh = trimesh.Trimesh(
        np.vstack([outer.vertices, inner.vertices]),
        np.vstack([outer.faces, inner.faces[:, ::-1] + len(outer.vertices)]),
    )
    p = np.column_stack([rng.uniform(-150, 150, n), rng.uniform(0, 250, n), np.full(n, -130.0)])
    d = np.column_stack([rng.normal(0, 0.3, n), rng.normal(1.2, 0.5, n), -np.ones(n)])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return mesh, np.concatenate([p, d], axis=1)


def test_exact_check_equals_a_brute_force_and_the_fast_one_is_stricter():
    mesh, poses = random_poses_in_a_cell(np.random.default_rng(0), 150)
    clearance = ToolClearance(mesh)
    exact = clearance.hits(poses)
    assert 0.1 < exact.mean() < 0.9  # both outcomes are exercised
    np.testing.assert_array_equal(exact, brute_force_hits(mesh, poses, 0.0))
    fast = clearance.hits(poses, exact=False)
    assert np.all(fast >= exact)
    # ... and stricter by at most its stated slack.
    assert np.all(fast <= brute_force_hits(mesh, poses, clearance.slack_mm + 1e-6))


def test_the_robot_modules_sampled_check_finds_no_more_hits():
    mesh, poses = random_poses_in_a_cell(np.random.default_rng(1), 150)
    gun = StraightGun.default()
    d = poses[:, 3:6]
    roll = np.cross(d, [1.0, 0.0, 0.0])
    roll /= np.linalg.norm(roll, axis=1, keepdims=True)
    theirs = tool_line_hits(
        PartCollider(mesh), poses[:, :3] - gun.standoff_mm * d, d, roll[:, None], gun.length_mm,
        0.0, gun.radius_mm, np.array(gun.wrist_in_flange_mm), gun.wrist_radius_mm,
    )[:, 0]  # fmt: skip
    ours = ToolClearance(mesh).hits(poses)
    assert theirs.any() and np.all(ours >= theirs)


def test_last_link_read_without_pinocchio_is_the_robot_models():
    pytest.importorskip("pinocchio")
    from paintnet.robot import load_robot

    robot = load_robot()
    gun = StraightGun.default()
    np.testing.assert_allclose(gun.wrist_in_flange_mm, robot.wrist_in_flange_mm, atol=1e-9)
    assert gun.wrist_radius_mm == robot.link_radius_mm[-1]
    assert (gun.length_mm, gun.radius_mm) == (robot.gun.length_mm, robot.gun.radius_mm)
    assert gun.rolls() == 1  # the default wrist lies on the gun's axis
    # The forearm: the last arm segment with a length between joint origins (to the wrist).
    o = robot.origins_mm(np.zeros(robot.nq))[:-2]
    lengths = np.linalg.norm(np.diff(o, axis=0), axis=1)
    k = int(np.flatnonzero(lengths > 1e-6)[-1])
    assert gun.forearm_mm == pytest.approx(lengths[k])
    assert gun.forearm_radius_mm == robot.link_radius_mm[k]


def grid_definition_hits(mesh, poses: np.ndarray, margin_mm: float) -> np.ndarray:
    """The fast test as defined: some point of the 10 mm surface grid lies within a sphere's
    radius + margin + the grid's slack, every sphere of every pose asked of one plain KD tree
    over the whole grid (no distance field, no early exit, default tree)."""
    from scipy.spatial import cKDTree

    from paintnet.robot.tool import SUBDIVIDE_MM, surface_grid

    grid = surface_grid(np.asarray(mesh.vertices), np.asarray(mesh.faces), SUBDIVIDE_MM)
    centres, rad = tool_spheres(poses, StraightGun.default())
    bound = np.broadcast_to(rad + margin_mm + SUBDIVIDE_MM / np.sqrt(3.0), centres.shape[:3])
    d, _ = cKDTree(grid).query(centres.reshape(-1, 3))
    return (d < bound.reshape(-1)).reshape(centres.shape[:3]).any(axis=(1, 2))


@pytest.mark.parametrize("scale", [1.0, 8.0])
def test_fast_check_equals_its_grid_definition(scale):
    """The distance field, the early exit per sphere group and the KD tree give the grid
    test's own answer: on the cell (poses in it: both outcomes), on slivers (a coarse mesh's
    long thin triangles, thousands of grid points each) and on a part 8x larger, whose field
    is coarser than ``VOXEL_MM``."""
    from paintnet.robot.tool import MAX_VOXELS, VOXEL_MM

    rng = np.random.default_rng(2)
    mesh, poses = random_poses_in_a_cell(rng, 120)
    v = np.asarray(mesh.vertices) * scale
    # a fan of slivers (1 mm wide, 300 mm long) across the cell's opening
    fan = np.array([[x, -5.0, z] for x in (-150.0, 150.0) for z in (-130.0, -129.0)]) * scale
    faces = np.vstack([mesh.faces, [[0, 1, 3], [0, 3, 2]] + np.array(len(v))])
    part = trimesh.Trimesh(np.vstack([v, fan]), faces, process=False)
    poses = poses.copy()
    poses[:, :3] *= scale
    clearance = ToolClearance(part)
    _, cell, field = clearance._field
    assert (cell > VOXEL_MM) == (scale > 1.0) and field.size <= MAX_VOXELS
    for margin in (-clearance.slack_mm, 1.0, 25.0):
        fast = clearance.hits(poses, margin, exact=False)
        np.testing.assert_array_equal(fast, grid_definition_hits(part, poses, margin))
        assert 0.05 < fast.mean() < 0.95  # both outcomes
