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


def _line(x0: float, n: int = 20, d=(1.0, 0.0, 0.0)) -> Program:  # noqa: ANN001
    p = np.stack([np.full(n, x0), np.linspace(-300, 300, n), np.zeros(n)], axis=1)
    return Program.from_strokes([np.hstack([p, np.tile(d, (n, 1))])])


def _fk_deposit(robot, report, program):  # noqa: ANN001, ANN202
    ok = report.reachable
    out = []
    for i in np.flatnonzero(ok):
        nozzle_b, axis_b = robot.tcp(report.joints[i])
        nozzle = BASE.to_part(nozzle_b[None])[0]
        axis = axis_b @ BASE.rotation().T
        out.append((i, nozzle, axis))
    return out


def test_fk_of_the_returned_joints_gives_back_each_pose() -> None:
    robot = load_robot("irb6640")
    program = _line(0.0)
    rep = check_program(program, robot=robot, base=BASE)
    assert rep.reachable_percent == 100.0
    for i, nozzle, axis in _fk_deposit(robot, rep, program):
        want = program.poses[i, :3] - 120.0 * program.poses[i, 3:6]
        assert np.linalg.norm(nozzle - want) <= 0.5
        assert np.degrees(np.arccos(np.clip(axis @ program.poses[i, 3:6], -1, 1))) <= 0.5


def test_a_pose_10_m_away_is_unreachable() -> None:
    program = _line(10_000.0, n=3)
    rep = check_program(program, base=BASE)
    assert rep.count("unreachable") == 3 and rep.reachable_percent == 0.0


def test_unknown_robot_and_bad_urdf_are_one_line_errors(tmp_path) -> None:  # noqa: ANN001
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
