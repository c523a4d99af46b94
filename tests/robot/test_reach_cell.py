"""A paint cell: strokes cut into face-runs, a rotary hanger with a hoist, the FK round trip
composed through the positioner, and the joint-space exports of a split program."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from paintnet.program import Program, Timing
from paintnet.robot import BasePose, check_program, load_robot
from paintnet.robot.cell import Hanger
from paintnet.robot.joint_targets import format_krl_joints, format_rapid_joints
from paintnet.robot.runs import face_runs, pieces


def _wrap_stroke() -> Program:
    """One stroke along the -y face of a box, round its corner, along the +x face."""
    a = np.stack([np.linspace(-300, 300, 10), np.full(10, -300.0), np.zeros(10)], 1)
    b = np.stack([np.full(10, 300.0), np.linspace(-300, 300, 10), np.zeros(10)], 1)
    return Program.from_strokes(
        [np.vstack([np.hstack([a, np.tile([0, 1.0, 0], (10, 1))]),
                    np.hstack([b, np.tile([-1.0, 0, 0], (10, 1))])])]
    )  # fmt: skip


def test_a_stroke_wrapping_a_corner_splits_into_face_runs_and_joins_on_one_station() -> None:
    program = _wrap_stroke()
    run = face_runs(program, corner_deg=50.0)
    assert run.tolist() == [0] * 10 + [1] * 10
    assert pieces(program, run, np.array([0, 0])).max() == 0  # same station: one piece
    assert pieces(program, run, np.array([0, 1])).tolist() == [0] * 10 + [1] * 10
    assert pieces(program, run, np.array([0, 0]), cut={1}).max() == 1  # cut at the corner


def test_a_raster_splits_at_its_turns() -> None:
    rows = []
    for k, y in enumerate((-200.0, 0.0, 200.0)):
        x = np.linspace(-400, 400, 12)[:: 1 if k % 2 == 0 else -1]
        rows.append(np.stack([x, np.full(12, y), np.zeros(12)], 1))
    p = np.vstack(rows)
    program = Program.from_strokes([np.hstack([p, np.tile([0, 0, -1.0], (len(p), 1))])])
    run = face_runs(program)
    assert run[-1] + 1 >= 3  # one run per pass (the short legs between them may be their own)
    assert np.all(np.diff(run) >= 0)


def test_hanger_station_base_is_the_inverse_of_turning_and_lifting_the_part() -> None:
    hanger = Hanger(100.0, -50.0)
    robot_base = BasePose(-1500.0, 200.0, -900.0, 10.0)
    rng = np.random.default_rng(0)
    pts = rng.uniform(-500, 500, (20, 3))
    for angle, lift in ((0.0, 0.0), (90.0, 0.0), (225.0, 700.0)):
        base = hanger.station_base(robot_base, angle, lift)
        # robot-frame coordinates of part points: through the part frame ...
        via_part = base.to_base(pts)
        # ... and through the cell frame (the part turned and lifted, the robot fixed)
        via_cell = robot_base.to_base(hanger.part_to_cell(pts, angle, lift))
        assert np.allclose(via_part, via_cell, atol=1e-9)


def _compose_fk(robot, report, i: int) -> tuple[np.ndarray, np.ndarray]:
    """Nozzle and axis of pose ``i`` in the part frame, from the joints through the robot base
    in the cell frame and the hanger state (explicit maths, not the station's part-frame base)."""
    st = report.stations[int(report.pose_station[i])]
    nozzle_r, axis_r = robot.tcp(report.joints[i])
    rb = st.robot_base
    c, s = np.cos(np.radians(rb.yaw_deg)), np.sin(np.radians(rb.yaw_deg))
    r_base = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    nozzle_c = r_base @ nozzle_r + [rb.x_mm, rb.y_mm, rb.z_mm]
    axis_c = r_base @ axis_r
    hanger = report.positioner
    a = np.array([hanger.axis_x_mm, hanger.axis_y_mm, 0.0])
    c, s = np.cos(np.radians(st.positioner_deg)), np.sin(np.radians(st.positioner_deg))
    r_turn = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    nozzle_p = r_turn.T @ (nozzle_c - a - [0, 0, st.lift_mm]) + a
    return nozzle_p, r_turn.T @ axis_c


def _all_round_box_program() -> Program:
    """Strokes on every side of a 700 mm box: bottom (spraying up), top, the four sides, and
    one stroke wrapping the -y face round a corner onto the +x face."""

    def line(start, end, d, n=8):
        p = np.linspace(start, end, n)
        return np.hstack([p, np.tile(d, (n, 1))])

    h = 350.0
    return Program.from_strokes(
        [
            line([-250, -150, -h], [250, -150, -h], [0, 0, 1.0]),
            line([-250, 150, -h], [250, 150, -h], [0, 0, 1.0]),
            line([-250, 0, h], [250, 0, h], [0, 0, -1.0]),
            line([-h, -250, 0], [-h, 250, 0], [1.0, 0, 0]),
            line([h, 250, 100], [h, -250, 100], [-1.0, 0, 0]),
            line([-250, h, 0], [250, h, 0], [0, -1.0, 0]),
            np.vstack(
                [line([-250, -h, -100], [250, -h, -100], [0, 1.0, 0]),
                 line([h, -250, -100], [h, 250, -100], [-1.0, 0, 0])]
            ),
        ]
    )  # fmt: skip


def test_a_box_painted_all_round_runs_on_a_hanger_and_fk_gives_back_each_pose() -> None:
    """Bottom, top, every side and a wrapping stroke: one robot, the part on a rotary hanger
    with a hoist; FK composed through the hanger state gives back every pose."""
    import trimesh

    robot = load_robot("irb6640")
    mesh = trimesh.creation.box((700.0, 700.0, 700.0))
    program = _all_round_box_program()
    fixed = check_program(program, mesh=mesh, timing=Timing.per_pose(0.1), robot=robot)
    rep = check_program(
        program, mesh=mesh, timing=Timing.per_pose(0.1), robot=robot, stations=4,
        positioner="hanger",
    )  # fmt: skip
    assert fixed.reachable_without_collision_percent < 80.0, fixed.summary()
    # Measured 100 %: the default bases just outside the swept circle reach 92.2 % (five poses
    # of the top stroke near the robot stop at a joint limit), so a base further out is tried.
    assert rep.reachable_without_collision_percent >= 99.0, rep.summary()
    assert (
        rep.reachable_without_collision_percent >= fixed.reachable_without_collision_percent + 15.0
    )
    assert rep.positioner is not None and len(rep.stations) > 4  # angles, and hoisted ones
    assert len({rep.stations[k].lift_mm for k in rep.pose_station}) >= 2  # the bottom hoisted
    wrap = program.stroke_index == 6
    assert rep.reachable[wrap].all()  # round the corner, from one angle or two
    for i in np.flatnonzero(rep.reachable):
        nozzle, axis = _compose_fk(robot, rep, i)
        want = program.poses[i, :3] - 120.0 * program.poses[i, 3:6]
        assert np.linalg.norm(nozzle - want) <= 0.5
        assert np.degrees(np.arccos(np.clip(axis @ program.poses[i, 3:6], -1, 1))) <= 0.5
    d = rep.to_dict()
    assert d["positioner"]["kind"] == "hanger"
    assert {p["station"] for p in d["poses"]} == set(rep.pose_station.tolist())
    assert sum(b - a + 1 for a, b, _ in d["pieces"]) == program.num_poses
    assert d["added_air_moves"] >= 1
    # one robot: one joint-space program in program order, hanger angle and hoist as axes
    rapid = format_rapid_joints(rep, program, 0)
    krl = format_krl_joints(rep, program, 0)
    solved = int(np.all(np.isfinite(rep.joints), axis=1).sum())
    assert rapid.count("MoveAbsJ") == solved
    assert krl.count("E2 ") == solved


def test_a_small_part_on_the_hanger_gets_a_base_its_joints_reach_from() -> None:
    """A 400 mm cube's two opposite faces: just outside the hanger's swept circle the nozzles sit
    ~0.1 reach from the irb6640's column and every pose stops at a joint limit from each of the
    default bases (measured before the retry: 65 % after the repair's hoists and turns); the
    bases further out run them all."""
    import trimesh

    from paintnet.robot.placement import HANGER_COMFORT_FRACTIONS, comfort_distances_mm

    n = 10
    y = np.linspace(-150.0, 150.0, n)
    a = np.stack([np.full(n, -200.0), y, np.zeros(n), *np.tile([[1.0], [0], [0]], n)], axis=1)
    b = np.stack([np.full(n, 200.0), y, np.zeros(n), *np.tile([[-1.0], [0], [0]], n)], axis=1)
    program = Program.from_strokes([a, b])
    robot = load_robot("irb6640")
    rep = check_program(
        program, mesh=trimesh.creation.box((400.0, 400.0, 400.0)), timing=Timing.per_pose(0.1),
        robot=robot, stations=4, positioner="hanger",
    )  # fmt: skip
    assert rep.reachable_without_collision_percent >= 99.0, rep.summary()
    # the retry's distances: the nozzles at each fraction of the reach from the column, and
    # only beyond the swept circle's clearance
    got = comfort_distances_mm(robot, 400.0, 320.0)
    assert got == pytest.approx([320.0 + f * robot.reach_mm() for f in HANGER_COMFORT_FRACTIONS])
    assert comfort_distances_mm(robot, 5000.0, 320.0) == []
