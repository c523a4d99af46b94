"""Reach check basics: FK round trip of the IK, far poses, a buried gun, bad robots."""

from __future__ import annotations

import json

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

from paintnet.errors import InputError  # noqa: E402
from paintnet.program import Program  # noqa: E402
from paintnet.robot import BasePose, check_program, load_robot  # noqa: E402

BASE = BasePose(-1800.0, 0.0, -800.0, 0.0)


def _line(x0: float, n: int = 20, d=(1.0, 0.0, 0.0)) -> Program:
    p = np.stack([np.full(n, x0), np.linspace(-300, 300, n), np.zeros(n)], axis=1)
    return Program.from_strokes([np.hstack([p, np.tile(d, (n, 1))])])


def _fk_deposit(robot, report, program):
    ok = report.reachable
    out = []
    for i in np.flatnonzero(ok):
        nozzle_b, axis_b = robot.tcp(report.joints[i])
        nozzle = BASE.to_part(nozzle_b[None])[0]
        axis = axis_b @ BASE.rotation().T
        out.append((i, nozzle, axis))
    return out


def _assert_fk_gives_back_poses(robot, rep, program) -> None:
    """Every reachable pose: the nozzle within 0.5 mm, the tool axis within 0.5 deg."""
    for i, nozzle, axis in _fk_deposit(robot, rep, program):
        want = program.poses[i, :3] - 120.0 * program.poses[i, 3:6]
        assert np.linalg.norm(nozzle - want) <= 0.5
        assert np.degrees(np.arccos(np.clip(axis @ program.poses[i, 3:6], -1, 1))) <= 0.5


def test_fk_of_the_returned_joints_gives_back_each_pose() -> None:
    robot = load_robot("irb6640")
    program = _line(0.0)
    rep = check_program(program, robot=robot, base=BASE)
    assert rep.reachable_percent == 100.0
    _assert_fk_gives_back_poses(robot, rep, program)


def test_a_pose_10_m_away_is_unreachable() -> None:
    program = _line(10_000.0, n=3)
    rep = check_program(program, base=BASE)
    assert rep.count("unreachable") == 3 and rep.reachable_percent == 0.0


def test_unknown_robot_and_bad_urdf_are_one_line_errors(tmp_path) -> None:
    with pytest.raises(InputError, match="unknown robot"):
        load_robot("no-such-robot")
    bad = tmp_path / "arm.urdf"
    bad.write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'>")
    with pytest.raises(InputError, match="URDF does not load") as e:
        load_robot(bad)
    assert "\n" not in str(e.value)
    dh = tmp_path / "arm.json"
    dh.write_text(json.dumps({"joints": [{"a_mm": 1}]}))
    with pytest.raises(InputError, match="missing"):
        load_robot(dh)


def test_a_program_in_metres_is_refused() -> None:
    program = _line(0.0)
    metres = program.with_poses(np.hstack([program.poses[:, :3] / 1000, program.poses[:, 3:]]))
    with pytest.raises(InputError, match="metres"):
        check_program(metres, base=BASE)
    with pytest.raises(InputError, match="metres"):  # against the part's size
        check_program(metres.with_poses(metres.poses * [10, 10, 10, 1, 1, 1]), mesh=_box(600.0))


def _box(size: float):
    import trimesh

    return trimesh.creation.box((size, size, size))


def test_a_gun_inside_the_part_collides_and_one_outside_does_not() -> None:
    mesh = _box(400.0)
    top = np.array([[0.0, 0.0, 200.0, 0.0, 0.0, -1.0]])  # on the top face, gun above it
    buried = np.array([[0.0, 0.0, -100.0, 0.0, 0.0, -1.0]])  # nozzle 20 mm inside the box
    program = Program.from_strokes([top, buried])
    rep = check_program(program, mesh=mesh, base=BASE)
    assert list(rep.status) == ["ok", "collision"]


def test_a_stroke_that_forces_a_wrist_flip_is_reported() -> None:
    """The spray axis sweeps past the forearm axis (a wrist singularity) at a small offset, the
    wrist centre fixed: any continuous solution swings joint 4 by ~180° within a step or two."""
    robot = load_robot("irb6640")
    q = np.array([0.0, 0.2, -0.2, 0.0, 0.0, 0.0])
    wrist = robot.origins_mm(q)[4]
    nozzle0, f = robot.tcp(q)
    arm = np.linalg.norm(nozzle0 - wrist)
    e1 = np.cross(f, [0.0, 0.0, 1.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(f, e1)
    t = np.linspace(-1.0, 1.0, 41)[:, None]
    d = f + 0.3 * t * e1 + 0.004 * e2
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    nozzle = wrist + arm * d
    program = Program.from_strokes([np.hstack([nozzle + 120.0 * d, d])])
    from paintnet.program import Timing

    rep = check_program(program, robot=robot, base=BasePose(), timing=Timing.per_pose(1.0))
    assert rep.count("wrist_flip") >= 1
    assert rep.count("unreachable") == 0
    # away from the singular direction the stroke is fine
    assert rep.status[0] == "ok" and rep.status[-1] == "ok"


def test_report_json_round_trips_the_numbers(tmp_path) -> None:
    program = _line(0.0, n=5)
    rep = check_program(program, base=BASE)
    d = rep.to_dict()
    assert d["reachable_percent"] == 100.0 and d["num_poses"] == 5
    assert d["cycle_time_s"] >= d["program_cycle_time_s"] - 1e-9
    assert len(d["poses"]) == 5 and all(len(p["joints"]) == 6 for p in d["poses"])
    json.dumps(d)


def test_a_track_reaches_a_stroke_longer_than_the_arm() -> None:
    n = 60
    p = np.stack([np.linspace(-3000, 3000, n), np.zeros(n), np.zeros(n)], axis=1)
    program = Program.from_strokes([np.hstack([p, np.tile([0.0, 1.0, 0.0], (n, 1))])])
    # Base 1.6 m behind the gun, facing +y; the track runs along the base y axis (part -x).
    fixed = check_program(program, base=BasePose(0.0, -1600.0, -700.0, 90.0))
    track = check_program(program, base=BasePose(3500.0, -1600.0, -700.0, 90.0), track_mm=7000.0)
    assert fixed.reachable_percent < 80.0
    assert track.reachable_percent == 100.0 and track.count("ok") == n
    assert track.joints[0, 0] > track.joints[-1, 0] + 4000.0  # the track carried the arm


def test_stations_with_per_stroke_speeds() -> None:
    """Strokes on the two long sides of a tall box (no base reaches all of both): a second
    station runs more of them, each stroke timed at its own speed."""
    import trimesh

    from paintnet.program import Timing

    n = 8
    x = np.linspace(-300, 300, n)
    south = np.stack([x, np.full(n, -300.0), np.zeros(n)], 1)
    north = np.stack([x, np.full(n, 300.0), np.zeros(n)], 1)
    program = Program.from_strokes(
        [np.hstack([south, np.tile([0.0, 1.0, 0.0], (n, 1))]),
         np.hstack([north, np.tile([0.0, -1.0, 0.0], (n, 1))])]
    )  # fmt: skip
    mesh = trimesh.creation.box((1200.0, 600.0, 1600.0))
    timing = Timing.per_stroke_speed([300.0, 500.0])
    one = check_program(program, mesh=mesh, timing=timing, stations=1)
    two = check_program(program, mesh=mesh, timing=timing, stations=2)
    assert one.reachable_without_collision_percent < 100.0
    # greedy stations: the second one adds what the first cannot run (not necessarily all of it)
    assert two.reachable_without_collision_percent > one.reachable_without_collision_percent
    assert len(two.bases) == 2 and sorted(two.stroke_station.tolist()) == [0, 1]


def _urdf(tmp_path):
    """A 6-axis arm as URDF: the irb6640 DH table's geometry, written joint by joint."""
    rows = [  # (xyz of the joint in its parent link, rpy, axis)
        ("0 0 0", "0 0 0"),
        ("0.32 0 0.78", "-1.5708 0 0"),
        ("1.075 0 0", "0 0 0"),
        ("0.2 0 0", "-1.5708 0 0"),
        ("0 0 1.1425", "1.5708 0 0"),
        ("0 0 0", "-1.5708 0 0"),
    ]
    links = "".join(f'<link name="l{i}"/>' for i in range(8))
    joints = "".join(
        f'<joint name="j{i + 1}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/>'
        f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="0 0 1"/>'
        f'<limit lower="-3" upper="3" effort="100" velocity="2"/></joint>'
        for i, (xyz, rpy) in enumerate(rows)
    )
    tool = (
        '<joint name="tool0" type="fixed"><parent link="l6"/><child link="l7"/>'
        '<origin xyz="0 0 0.2" rpy="0 0 0"/></joint>'
    )
    path = tmp_path / "arm.urdf"
    path.write_text(f'<robot name="arm">{links}{joints}{tool}</robot>')
    return path


def test_a_urdf_arm_loads_and_checks(tmp_path) -> None:
    robot = load_robot(_urdf(tmp_path))
    assert robot.nq == 6 and robot.name == "arm"
    program = _line(0.0)
    rep = check_program(program, robot=robot, base=BASE)
    assert rep.reachable_percent == 100.0
    _assert_fk_gives_back_poses(robot, rep, program)
