"""An angled gun head: FK round trip, the tool line, the roll chosen for clearance in a slot."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from paintnet.program import Program, Timing
from paintnet.robot import BasePose, Gun, ReachConfig, check_program, load_robot
from paintnet.robot.ik import seeds, solve_ik
from paintnet.robot.roll import candidate_rolls, choose_rolls, roll_basis, tool_line

BASE = BasePose(-1800.0, 0.0, -800.0, 0.0)


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return math.degrees(math.acos(float(np.clip(a @ b, -1.0, 1.0))))


def _assert_fk_round_trip(robot, rep, program) -> None:
    """Every reachable pose: the nozzle within 0.5 mm, the spray axis within 0.5 deg."""
    assert rep.reachable.any()
    for i in np.flatnonzero(rep.reachable):
        nozzle_b, axis_b = robot.tcp(rep.joints[i])
        nozzle = BASE.to_part(nozzle_b[None])[0]
        want = program.poses[i, :3] - 120.0 * program.poses[i, 3:6]
        assert np.linalg.norm(nozzle - want) <= 0.5
        assert _angle_deg(axis_b @ BASE.rotation().T, program.poses[i, 3:6]) <= 0.5


def _tool_x(robot, rep) -> np.ndarray:
    return np.array([robot.tool_pose(q)[1][:, 0] @ BASE.rotation().T for q in rep.joints])


@pytest.mark.parametrize("angle", [45.0, 90.0])
def test_fk_round_trip_with_an_angled_head(angle: float) -> None:
    robot = load_robot("irb6640", gun=Gun(300.0, 40.0, angle))
    n = 20
    p = np.stack([np.zeros(n), np.linspace(-300, 300, n), np.zeros(n)], axis=1)
    program = Program.from_strokes([np.hstack([p, np.tile([1.0, 0.0, 0.0], (n, 1))])])
    rep = check_program(program, robot=robot, base=BASE)
    assert rep.reachable_percent == 100.0
    assert rep.config.gun_angle_deg == angle  # the loaded model's gun is the one checked
    _assert_fk_round_trip(robot, rep, program)
    # The spray axis is at the head angle from the body (flange z).
    o = robot.origins_mm(rep.joints[0])
    body = (o[-1] - o[-2]) / np.linalg.norm(o[-1] - o[-2])
    assert _angle_deg(body, robot.tcp(rep.joints[0])[1]) == pytest.approx(angle, abs=1e-6)


@pytest.mark.parametrize("angle", [0.0, 45.0, 90.0])
def test_tool_line_from_pose_and_roll_is_the_forward_kinematics(angle: float) -> None:
    robot = load_robot("irb6640", gun=Gun(300.0, 40.0, angle))
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(robot.lower, robot.upper) * 0.7
        nozzle, rot = robot.tool_pose(q)
        flange, wrist = tool_line(
            nozzle[None], rot[None, :, 2], rot[None, None, :, 0], 300.0, angle,
            robot.wrist_in_flange_mm,
        )  # fmt: skip
        o = robot.origins_mm(q)
        assert np.linalg.norm(flange[0, 0] - o[-2]) < 1e-6
        assert np.linalg.norm(wrist[0, 0] - o[-3]) < 1e-6


def test_ik_follows_a_given_roll_without_losing_the_pose() -> None:
    robot = load_robot("irb6640", gun=Gun(300.0, 40.0, 90.0))
    target, axis = np.array([1500.0, 200.0, 1200.0]), np.array([1.0, 0.0, 0.0])
    for roll in ([0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]):
        ref = np.array(roll)
        res = next(
            r
            for r in (
                solve_ik(robot, target, axis, q0, 100, roll_ref=ref) for q0 in seeds(robot, target)
            )
            if r.converged
        )
        nozzle, rot = robot.tool_pose(res.q)
        assert np.linalg.norm(nozzle - target) <= 0.05
        assert _angle_deg(rot[:, 2], axis) <= 0.06
        assert _angle_deg(rot[:, 0], ref) <= 5.0


def _slow_best_cost(hits: np.ndarray, step_cost: float) -> float:
    """Every roll sequence moving at most one candidate per pose: the cheapest total."""
    n, k = hits.shape
    best = math.inf
    for seq in itertools.product(range(k), repeat=n):
        steps = [min((b - a) % k, (a - b) % k) for a, b in zip(seq[:-1], seq[1:])]
        if max(steps, default=0) > 1:
            continue
        best = min(best, sum(hits[i, s] for i, s in enumerate(seq)) + step_cost * sum(steps))
    return best


def test_roll_choice_is_the_cheapest_continuous_sequence() -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        hits = rng.random((4, 5)) < 0.5
        pick = choose_rolls(hits, step_cost=0.1)
        steps = [min((b - a) % 5, (a - b) % 5) for a, b in zip(pick[:-1], pick[1:])]
        assert max(steps) <= 1  # no roll jump between neighbours
        cost = hits[np.arange(4), pick].sum() + 0.1 * sum(steps)
        assert cost == pytest.approx(_slow_best_cost(hits, 0.1))


def _slot():
    """A compartment 300 mm wide, 400 deep and 400 high, open towards −x (the robot)."""
    import trimesh

    t = 20.0

    def box(size, at):
        return trimesh.creation.box(size, trimesh.transformations.translation_matrix(at))

    return trimesh.util.concatenate(
        [
            box((400, t, 440), (0, 160, 0)),  # the wall sprayed
            box((400, t, 440), (0, -160, 0)),  # the opposite wall
            box((t, 340, 440), (210, 0, 0)),  # the back
            box((400, 300, t), (0, 0, 210)),
            box((400, 300, t), (0, 0, -210)),
        ]
    )


def test_a_slot_wall_a_straight_gun_cannot_spray_is_sprayed_with_a_90_deg_head() -> None:
    """Spraying the inner side wall 120 mm away puts a straight 300 mm gun through the
    opposite wall, 300 mm away; a 90° head with its roll chosen for clearance points the body
    out of the opening."""
    mesh = _slot()
    n = 15
    p = np.stack([np.linspace(-100, 100, n), np.full(n, 150.0), np.linspace(-50, 50, n)], axis=1)
    program = Program.from_strokes([np.hstack([p, np.tile([0.0, 1.0, 0.0], (n, 1))])])
    timing = Timing.per_pose(0.5)
    straight = check_program(program, mesh=mesh, base=BASE, timing=timing)
    assert straight.reachable_percent == 100.0
    assert straight.count("collision") == n
    robot = load_robot("irb6640", gun=Gun(300.0, 40.0, 90.0))
    angled = check_program(program, mesh=mesh, robot=robot, base=BASE, timing=timing)
    assert angled.reachable_without_collision_percent == 100.0, angled.summary()
    assert angled.count("wrist_flip") == 0
    _assert_fk_round_trip(robot, angled, program)
    x = _tool_x(robot, angled)
    assert np.all(x[:, 0] < -0.7)  # the body leaves towards the opening
    turns = [_angle_deg(a, b) for a, b in zip(x[:-1], x[1:])]
    assert max(turns) <= 20.0  # roll continuity along the stroke
    # Without the roll search (one candidate) the free roll's choice collides.
    free = check_program(
        program, mesh=mesh, robot=robot, base=BASE, timing=timing,
        config=ReachConfig(roll_candidates=1),
    )  # fmt: skip
    assert free.count("collision") > 0


def test_roll_basis_is_transported_along_the_stroke() -> None:
    t = np.linspace(0.0, 1.0, 30)
    d = np.stack([np.cos(t), np.sin(t), 0.2 * t], axis=1)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    e1, e2 = roll_basis(d)
    assert np.allclose(np.sum(e1 * d, axis=1), 0, atol=1e-9)
    assert np.allclose(np.sum(e2 * d, axis=1), 0, atol=1e-9)
    rolls = candidate_rolls(e1, e2, 8)
    turn = np.degrees(np.arccos(np.clip(np.sum(rolls[1:] * rolls[:-1], axis=2), -1, 1)))
    step = np.degrees(np.arccos(np.clip(np.sum(d[1:] * d[:-1], axis=1), -1, 1)))
    assert np.all(turn <= step[:, None] + 1e-6)  # a candidate turns as little as the axis


def test_a_zero_radius_capsule_touches_nothing() -> None:
    from paintnet.robot.collide import PartCollider
    from paintnet.robot.roll import tool_line_hits

    col = PartCollider(_slot())
    d = np.array([[0.0, 1.0, 0.0]])
    rolls = candidate_rolls(*roll_basis(d), 4)
    nozzle = np.array([[0.0, 30.0, 0.0]])
    args = (col, nozzle, d, rolls, 300.0, 0.0)
    assert tool_line_hits(*args, 40.0, np.array([0, 0, -200.0]), 0.0).all()  # the gun hits
    assert not tool_line_hits(*args, 0.0, np.array([0, 0, -200.0]), 0.0).any()
