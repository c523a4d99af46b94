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
