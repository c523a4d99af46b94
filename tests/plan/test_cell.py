"""The robot cell in the plan's loop: blocked poses, the cell choice, joint-speed slowing, and
``plan --cell`` against ``paintnet reach`` of the written files."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import trimesh

from paintnet.plan.cell import CellConfig, follow_joints, pick_cell
from paintnet.program import Program
from paintnet.sim import SprayParams, prepare_surface


def _slow_follow(program, v, q, vmax):
    out = list(v)
    for i in range(program.num_poses - 1):
        if program.stroke_index[i] != program.stroke_index[i + 1]:
            continue
        dq = np.abs(q[i + 1] - q[i])
        if not np.all(np.isfinite(dq)):
            dq = np.nan_to_num(dq, nan=0.0)
        need = max(float(d / m) for d, m in zip(dq, vmax)) * (1 + 1e-3)
        step = float(np.linalg.norm(program.poses[i + 1, :3] - program.poses[i, :3]))
        if need > 0 and step > 0 and step / out[i] < need:
            out[i] = step / need
    return np.array(out)


def test_follow_joints_equals_the_slow_loop_and_only_slows(rng):
    strokes = [np.c_[rng.uniform(0, 500, (n, 3)), np.tile([0, 0, -1.0], (n, 1))] for n in (7, 1, 9)]
    strokes[0][4] = strokes[0][3]  # a zero-length interval (a pause): no speed to lower
    program = Program.from_strokes(strokes)
    n = program.num_poses
    v = rng.uniform(100, 1000, n)
    q = np.cumsum(rng.normal(0, 0.05, (n, 6)), axis=0)
    q[3, 2] = np.nan  # an unsolved pose: its intervals are judged by the other joints
    vmax = np.full(6, 0.2)
    fast, slowed = follow_joints(program, v, q, vmax)
    np.testing.assert_allclose(fast, _slow_follow(program, v, q, vmax))
    assert np.all(fast <= v) and slowed == int(np.sum(fast < v)) and slowed > 0
    assert np.all(fast > 0) and fast[3] == v[3]
    again, more = follow_joints(program, fast, q, vmax)  # what it wrote, the joints follow
    np.testing.assert_allclose(again, fast)
    assert more == 0
    floor, _ = follow_joints(program, v, q, vmax, min_speed_mm_s=150.0)  # never below the floor
    np.testing.assert_allclose(floor, np.where(fast < v, np.minimum(v, np.maximum(fast, 150.0)), v))
    skip = np.zeros(n, dtype=bool)
    skip[1:] = fast[:-1] < v[:-1]  # every slowed interval's arriving pose flips: none slowed
    kept, none = follow_joints(program, v, q, vmax, skip=skip)
    np.testing.assert_allclose(kept, v)
    assert none == 0


def test_a_thinned_check_keeps_stroke_ends_and_the_program_s_own_time(rng):
    from paintnet.plan.cell import thin_for_check
    from paintnet.program import Timing

    strokes = [np.c_[np.cumsum(rng.uniform(1, 3, (n, 3)), 0), np.tile([0, 0, -1.0], (n, 1))]
               for n in (50, 3, 41)]  # fmt: skip
    program = Program.from_strokes(strokes)
    timing = Timing.per_pose_speed(rng.uniform(200, 900, program.num_poses).tolist())
    thin, thin_timing, index = thin_for_check(program, timing, 30)
    assert 20 <= thin.num_poses <= 40 < program.num_poses  # about 30
    np.testing.assert_array_equal(thin.poses, program.poses[index])
    ends = np.r_[program.stroke_starts, program.stroke_starts + program.stroke_lengths - 1]
    assert set(ends) <= set(index.tolist()) and thin.num_strokes == 3
    assert thin_timing.spray_time_s(thin) == pytest.approx(timing.spray_time_s(program))
    same, t2, i2 = thin_for_check(program, timing, 1000)
    assert same is program and t2 is timing and (i2 == np.arange(program.num_poses)).all()


def test_auto_picks_the_hanger_for_a_part_sprayed_all_round_and_one_robot_for_a_front(rng):
    from paintnet.synth import generate_sample

    for category in ("cuboids", "windows", "containers"):  # all painted front and back
        _, expert, _ = generate_sample(category, 31, 0)
        assert pick_cell(expert, "auto") == ("hanger", 4), category
    # a panel sprayed from its front only (along +y, tilted up to 30° either way)
    tilt = np.radians(rng.uniform(-30, 30, 200))
    d = np.c_[np.sin(tilt), np.cos(tilt), rng.normal(0, 0.2, 200)]
    front = Program.from_strokes([np.c_[rng.uniform(0, 900, (200, 3)), d]])
    assert pick_cell(front, "auto") == ("none", 1)
    assert pick_cell(front, "hanger", 3) == ("hanger", 3)
    assert pick_cell(front, "robot", 2) == ("none", 2)
    with pytest.raises(Exception, match="unknown cell"):
        CellConfig(cell="gantry")


def test_a_blocked_pose_and_its_like_are_refused_and_the_sketch_check_shares_it():
    from paintnet.plan.clearance import ClearanceConfig, PoseCheck

    mesh = trimesh.creation.box((500.0, 360.0, 240.0))
    check = PoseCheck(prepare_surface(mesh, SprayParams()), mesh, 120.0, ClearanceConfig())
    sketch = check.for_sketch()
    down = np.array([0.0, 0.0, -1.0])
    tilted = np.array([math.sin(math.radians(25)), 0.0, -math.cos(math.radians(25))])
    p = np.array([[0.0, 0.0, 120.0], [20.0, 0.0, 120.0], [0.0, 0.0, 120.0], [80.0, 0.0, 120.0]])
    d = np.array([down, down, tilted, down])
    assert check.clear(p, d).all()
    check.block(p[:1], d[:1], radius_mm=30.0, angle_deg=15.0)
    # near and aimed alike: refused; aimed 25° off or 80 mm away: kept
    assert check.clear(p, d).tolist() == [False, False, True, True]
    assert sketch.clear(p, d).tolist() == [False, False, True, True]
    check.block(p[3:], d[3:], radius_mm=30.0, angle_deg=15.0)  # blocks add up
    assert check.num_blocked == 2 and check.clear(p, d).tolist() == [False, False, True, False]


def test_cli_plan_cell_writes_the_check_paintnet_reach_gives_of_its_files(tmp_path):
    pytest.importorskip("pinocchio")
    from paintnet.cli import main
    from paintnet.io.trajectory import read_trajectory

    mesh = tmp_path / "small.obj"
    trimesh.creation.box((200.0, 150.0, 80.0)).export(mesh)
    out = tmp_path / "plan"
    argv = ["plan", "--mesh", str(mesh), "--out", str(out), "--no-sketch", "--no-report",
            "--no-baseline", "--no-progress", "--cell", "auto"]  # fmt: skip
    assert main(argv) == 0
    plan = json.loads((out / "plan.json").read_text())
    reach = plan["reach"]
    assert reach["cell"] == {"positioner": "hanger", "stations": 4}  # painted all round
    n = read_trajectory(out / "trajectory.txt").num_poses
    assert reach["num_poses"] == n and sum(reach["status_counts"].values()) == n
    assert reach["reachable_without_collision_percent"] >= 99.0
    assert plan["robot_cycle_time_s"] == reach["cycle_time_s"] >= plan["cycle_time_s"]
    assert plan["cell_rounds"][0]["poses"] == n and plan["config"]["cell"]["cell"] == "auto"
    # the written program, checked by paintnet reach in the same cell, gives the same figures
    again = tmp_path / "reach"
    argv = ["reach", "--trajectory", str(out / "trajectory.txt"), "--mesh", str(mesh),
            "--timing-from", str(out / "plan.json"), "--base", "auto", "--positioner", "hanger",
            "--stations", "4", "--no-picture", "--out", str(again)]  # fmt: skip
    assert main(argv) == 0
    rep = json.loads((again / "reach.json").read_text())
    for key in ("status_counts", "reachable_without_collision_percent", "cycle_time_s"):
        assert rep[key] == reach[key], key


@pytest.mark.parametrize(
    "robot, text",
    [("nosuch", None), ("bad.json", "{not json"), ("bad.urdf", "<robot>")],
)
def test_cli_plan_cell_refuses_a_robot_it_cannot_load_in_one_line_and_writes_nothing(
    tmp_path, capfd, robot, text
):
    """An unknown name, a DH table or a URDF that does not parse: one line naming it (the URDF
    parser's own prints on descriptor 2 silenced), exit 2, no output folder."""
    if robot.endswith(".urdf"):
        pytest.importorskip("pinocchio")
    from paintnet.cli import main

    mesh = tmp_path / "small.obj"
    trimesh.creation.box((200.0, 150.0, 80.0)).export(mesh)
    if text is not None:
        (tmp_path / robot).write_text(text)
        robot = str(tmp_path / robot)
    out = tmp_path / "plan"
    argv = ["plan", "--mesh", str(mesh), "--out", str(out), "--no-sketch", "--no-report",
            "--no-baseline", "--no-progress", "--cell", "robot", "--robot", robot]  # fmt: skip
    assert main(argv) == 2
    err = [x for x in capfd.readouterr().err.splitlines() if not x.startswith("INFO")]
    assert len(err) == 1 and robot in err[0] and "error" in err[0], err
    assert not out.exists()


def test_tours_priced_for_cell_state_changes_run_each_state_s_strokes_together(rng):
    from paintnet.plan.order import insert_tour, order_tour, tour_length_mm

    def stroke(c):
        p = c + np.cumsum(rng.normal(0, 20, (6, 3)), axis=0)
        return np.c_[p, np.tile([0.0, 0.0, -1.0], (6, 1))]

    strokes = [stroke(rng.uniform(-800, 800, 3)) for _ in range(24)]
    groups = rng.integers(0, 4, 24)
    plain, plain_flip = order_tour(strokes)
    order, flip = order_tour(strokes, groups=groups, switch_mm=5000.0)
    assert sorted(order) == list(range(24))
    switches = int(np.sum(groups[order][1:] != groups[order][:-1]))
    assert switches == len(np.unique(groups)) - 1  # one run per state
    cost = tour_length_mm(strokes, order, flip, groups=groups, switch_mm=5000.0)
    assert cost <= tour_length_mm(strokes, plain, plain_flip, groups=groups, switch_mm=5000.0)
    assert order_tour(strokes, groups=groups, switch_mm=0.0) == (plain, plain_flip)
    # the first 6 strokes fixed (a sketch's): the others join a neighbour of their own state
    fixed_groups = np.r_[np.repeat([0, 1, 2], 2), groups[6:] % 3]
    order, flip = insert_tour(strokes, 6, groups=fixed_groups, switch_mm=5000.0)
    assert [k for k in order if k < 6] == list(range(6)) and not any(
        flip[order.index(k)] for k in range(6)
    )
    assert int(np.sum(fixed_groups[order][1:] != fixed_groups[order][:-1])) == 2


def test_cli_plan_cell_refuses_a_part_the_cell_cannot_hold_before_any_work(tmp_path, capfd):
    pytest.importorskip("pinocchio")
    from paintnet.cli import main

    mesh = tmp_path / "wall.obj"
    trimesh.creation.box((6000.0, 40.0, 1000.0)).export(mesh)  # kr16: 2.45 m reach with its gun
    out = tmp_path / "plan"
    argv = ["plan", "--mesh", str(mesh), "--out", str(out), "--no-sketch", "--no-report",
            "--no-baseline", "--no-progress", "--cell", "robot", "--robot", "kr16"]  # fmt: skip
    assert main(argv) == 2
    err = [x for x in capfd.readouterr().err.splitlines() if not x.startswith("INFO")]
    assert len(err) == 1 and "6000 mm across" in err[0] and "kr16" in err[0], err
    assert not out.exists()
