"""Generated parts: what one robot of a cell gets (the strokes on one side) is reachable.

The synthetic experts paint every face of a part, the bottom and the far side included, which no
single fixed robot reaches (the gun would have to point back at the arm); a cell runs them from
several stations (``stations=``). Here: the strokes facing one side of each part, placed with
``base="auto"``, are ≥ 99 % reachable without collision, and forward kinematics of the returned
joints gives back every reachable pose (≤ 0.5 mm, ≤ 0.5°).
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from paintnet.program import Program, Timing
from paintnet.robot import check_program, load_robot
from paintnet.robot.placement import thin_program
from paintnet.synth import generate_sample


def one_side(category: str, index: int, max_poses: int) -> tuple[object, Program, float]:
    """The part, the strokes spraying along the largest side stroke's direction (thinned), and
    the thinned program's seconds per pose."""
    mesh, full, _ = generate_sample(category, 0, index)
    strokes = full.strokes()
    side = [s for s in strokes if np.linalg.norm(s[:, 3:5].mean(axis=0)) > 0.5]
    u = max(side, key=len)[:, 3:5].mean(axis=0)
    u /= np.linalg.norm(u)
    facing = Program.from_strokes([s for s in strokes if s[:, 3:5].mean(axis=0) @ u > 0.8])
    program = thin_program(facing, max_poses)
    return mesh, program, 0.004 * facing.num_poses / program.num_poses


def assert_fk_round_trip(robot, report, program) -> None:
    for i in np.flatnonzero(report.reachable):
        k = (
            0
            if report.stroke_station is None
            else int(report.stroke_station[program.stroke_index[i]])
        )
        base = report.bases[k] if report.bases else report.base
        nozzle_b, axis_b = robot.tcp(report.joints[i])
        nozzle = base.to_part(nozzle_b[None])[0]
        axis = axis_b @ base.rotation().T
        want = program.poses[i, :3] - 120.0 * program.poses[i, 3:6]
        assert np.linalg.norm(nozzle - want) <= 0.5
        cos = np.clip(axis @ program.poses[i, 3:6], -1.0, 1.0)
        assert np.degrees(np.arccos(cos)) <= 0.5


@pytest.mark.parametrize("category", ["windows", "cuboids"])
def test_one_side_of_a_generated_part_is_reachable_with_auto_base(category: str) -> None:
    robot = load_robot("irb6640")
    mesh, program, dt = one_side(category, 0, 150)
    rep = check_program(program, mesh=mesh, timing=Timing.per_pose(dt), robot=robot, base="auto")
    assert rep.reachable_without_collision_percent >= 99.0, rep.summary()
    assert_fk_round_trip(robot, rep, program)
