"""The cell's repair: a run the hanger's first states leave at a joint limit gets its own hoist
height (or a small turn), and FK through that new state gives back each pose."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from paintnet.program import Program, Timing
from paintnet.robot import BasePose, load_robot
from paintnet.robot.cell import Hanger, ReachConfig, Station
from paintnet.robot.check import GOOD_FINAL, _Evaluation
from paintnet.robot.collide import PartCollider
from paintnet.robot.placement import LIFT_STEP_MM, REPAIR_LIFTS_MM, repair_states


def test_repair_states_move_the_hoist_first_then_turn_and_are_distinct() -> None:
    states = repair_states(90.0, 1218.0)
    n_lifts = len(REPAIR_LIFTS_MM)
    assert states[0] == (90.0, 1300.0)  # 1218 + 100, on the 100 mm grid: the nearest first
    assert [h for _, h in states[:n_lifts]] == [
        1300.0, 1100.0, 1400.0, 1000.0, 1500.0, 900.0, 1800.0, 600.0, 2100.0, 300.0
    ]  # fmt: skip
    assert all(a == 90.0 for a, _ in states[:n_lifts])  # the hoist alone first
    assert len(set(states)) == len(states)
    assert (90.0, 1218.0) not in states  # never the failing state itself
    assert {a for a, _ in states} == {90.0, 120.0, 60.0}
    assert all(h % LIFT_STEP_MM == 0 for _, h in states[:n_lifts])  # moved lifts on the grid
    assert (60.0, 1218.0) in states  # a turn at the run's own lift
    assert repair_states(350.0, 0.0)[n_lifts][0] == 20.0  # angles wrap


def _tall_face_passes() -> Program:
    """Vertical raster passes down and up the -x face of a 1 447 mm tall box (spraying +x)."""
    strokes = []
    for k, y in enumerate((-526.0, 0.0, 263.0)):
        z = np.linspace(700.0, -700.0, 8)[:: 1 if k % 2 == 0 else -1]
        p = np.stack([np.full(8, -622.0), np.full(8, y), z], axis=1)
        strokes.append(np.hstack([p, np.tile([1.0, 0.0, 0.0], (8, 1))]))
    return Program.from_strokes(strokes)


def test_a_tall_face_the_fixed_hoist_height_fails_runs_whole_at_its_own_lift() -> None:
    """The state the hanger search chose for cuboid 0000 of the generated set (robot 1.7 m
    from the axis, the part at its lowest fixed height) folds the arm at the low ends of the
    side passes; the repair hoists those passes and FK through the new state gives back
    every pose (<= 0.5 mm, <= 0.5 deg)."""
    import trimesh

    robot = load_robot("irb6640")
    mesh = trimesh.creation.box((1244.0, 1287.0, 1447.0))
    program = _tall_face_passes()
    cfg = ReachConfig()
    hanger = Hanger(0.0, 0.0)
    robot_base = BasePose(-1701.0, 0.0, -1680.0, 0.0)
    cell = [Station(hanger.station_base(robot_base, a, 0.0), 0, robot_base, a, 0.0)
            for a in (0.0, 90.0, 180.0, 270.0)]  # fmt: skip
    run = program.stroke_index.copy()
    ev = _Evaluation(
        robot, program, Timing.per_pose(0.1), PartCollider(mesh, 15.0), cfg, cell, run,
        program.stroke_index.copy(), hanger, robot_base,
    )  # fmt: skip
    first = np.zeros(program.num_strokes, dtype=np.int64)
    before = ev.run(first, set())
    assert np.sum(np.isin(before[0], ["joint_limit", "unreachable"])) >= 3, before[0]
    station, cut = ev.repair(first, before)
    status, q, *_ = ev.run(station, cut)
    assert np.all(np.isin(status, GOOD_FINAL)), status
    assert len(ev.cell) > len(cell)  # new states joined the cell
    lifts = {ev.cell[k].lift_mm for k in station}
    assert lifts - {0.0}  # some pass runs hoisted
    for i in range(program.num_poses):
        st = ev.cell[int(station[run[i]])]
        nozzle_r, axis_r = robot.tcp(q[i])
        # robot frame -> cell frame -> part frame (turned back by the hanger, lowered by the lift)
        nozzle_c = robot_base.to_part(nozzle_r[None])[0]
        axis_c = axis_r @ robot_base.rotation().T
        nozzle = hanger.cell_to_part(nozzle_c[None], st.positioner_deg, st.lift_mm)[0]
        axis = hanger.cell_to_part(axis_c[None], st.positioner_deg) - hanger.cell_to_part(
            np.zeros((1, 3)), st.positioner_deg
        )
        want = program.poses[i, :3] - 120.0 * program.poses[i, 3:6]
        assert np.linalg.norm(nozzle - want) <= 0.5
        cos = float(np.clip(axis[0] @ program.poses[i, 3:6], -1.0, 1.0))
        assert np.degrees(np.arccos(cos)) <= 0.5
