"""The cell check's robot arm in the 3-D view: the link chain is the forward kinematics in the
part frame, the page stays small, and a plan report with ``--cell auto`` plays its arm in a real
browser (headless Chromium, as tests/viz/test_view3d.py)."""

from __future__ import annotations

import base64
import json
import math
from dataclasses import replace

import numpy as np
import pytest
import trimesh

from paintnet.program import Program
from paintnet.robot.cell import STATUSES
from paintnet.robot.model import builtin_table
from paintnet.robot.view import MAX_SAMPLES, arm_block, sample_poses
from tests.viz.test_view3d import _data_block, _run_chromium, needs_chromium

pytest.importorskip("pinocchio")  # the robot model (the robot extra; CI has it)


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    """``plan --no-sketch --cell auto`` of a 200 × 150 × 80 mm box (the hanger: all round),
    written with its report."""
    pytest.importorskip("matplotlib")
    from paintnet.plan.cell import CellConfig
    from paintnet.plan.pipeline import PlanConfig, plan_part
    from paintnet.plan.report import write_plan
    from paintnet.sim import SprayParams

    mesh = trimesh.creation.box(extents=(200, 150, 80))
    cfg = PlanConfig(baseline=False, use_sketch=False, cell=CellConfig(cell="auto"))
    params = SprayParams()
    res = plan_part(mesh, cfg=cfg, params=params, progress=lambda m: None)
    out = tmp_path_factory.mktemp("plan") / "out"
    write_plan(out, res, cfg, params, {"mesh": "part"}, mesh=mesh)
    return res, out


def _arrays(block: dict) -> dict[str, np.ndarray]:
    def dec(key: str, dtype: str) -> np.ndarray:
        return np.frombuffer(base64.b64decode(block[key]), dtype=dtype)

    s, j = block["samples"], block["points"]
    return {
        "pose": dec("pose", "<u4"),
        "piece": dec("piece", "<u4"),
        "station": dec("station", "<u2"),
        "status": dec("status", "<u1"),
        "drawn": dec("drawn", "<u1").astype(bool),
        "chain": dec("chain", "<f4").reshape(s, j, 3).astype(np.float64),
    }


def _dh_origins(q: np.ndarray) -> np.ndarray:
    """Joint origins and the flange of the built-in irb6640 by plain standard DH (numpy),
    base frame, mm: an independent forward kinematics."""
    origins, t = [np.zeros(3)], np.eye(4)
    for qi, j in zip(q, builtin_table("irb6640")["joints"]):
        th, al = qi + math.radians(j["offset_deg"]), math.radians(j["alpha_deg"])
        ct, st, ca, sa = math.cos(th), math.sin(th), math.cos(al), math.sin(al)
        a = np.array(
            [[ct, -st * ca, st * sa, j["a_mm"] * ct], [st, ct * ca, -ct * sa, j["a_mm"] * st],
             [0.0, sa, ca, j["d_mm"]], [0.0, 0.0, 0.0, 1.0]]
        )  # fmt: skip
        t = t @ a
        origins.append(t[:3, 3].copy())
    return np.array(origins)  # (7, 3): joints 1-6, the flange


def test_the_chain_is_the_forward_kinematics_in_the_part_frame(planned):
    res, _ = planned
    rep, model = res.reach, res.robot
    assert rep.positioner is not None and len(rep.stations) > 1  # the hanger cell
    block = arm_block(rep, model)
    a = _arrays(block)
    n = rep.num_poses
    assert block["samples"] == n <= MAX_SAMPLES and (a["pose"] == np.arange(n)).all()
    assert a["drawn"].all() and block["points"] == model.nq + 2
    assert [STATUSES[c] for c in a["status"]] == list(rep.status)
    standoff = rep.config.standoff_mm
    poses = res.program.poses
    station = rep.station_of_pose()
    gun = model.gun.length_mm
    for i in range(n):
        chain, st = a["chain"][i], rep.stations[station[i]]
        assert a["station"][i] == station[i]
        q = rep.joints[i]
        # the nozzle: the model's tool pose placed at the station's base, and the program's
        # deposit point less the standoff along the spray direction
        tcp, rot = model.tool_pose(q)
        np.testing.assert_allclose(chain[-1], st.base.to_part(tcp[None])[0], atol=1e-3)
        if rep.status[i] == "ok":
            d = poses[i, 3:] / np.linalg.norm(poses[i, 3:])
            assert np.linalg.norm(chain[-1] - (poses[i, :3] - standoff * d)) < 1.0
            # a straight gun: the flange sits the gun's length behind the nozzle, on its axis
            np.testing.assert_allclose(chain[-2], chain[-1] - gun * d, atol=1.0)
        # every joint origin and the flange: plain DH, then the station's base
        np.testing.assert_allclose(chain[:-1], st.base.to_part(_dh_origins(q)), atol=1e-2)
        # seen from the cell (the hanger turning the part back), the robot stands still at its
        # one base: only the part moves in the cell
        cell = rep.positioner.part_to_cell(chain[:1], st.positioner_deg, st.lift_mm or 0.0)
        np.testing.assert_allclose(cell[0], st.robot_base.translation(), atol=1e-6)
    assert len({(round(s.base.x_mm), round(s.base.y_mm)) for s in rep.stations}) > 1
    assert block["note"].startswith("robot drawn in the part's frame")
    assert block["summary"]["reachable_without_collision_percent"] == pytest.approx(
        rep.reachable_without_collision_percent, abs=1e-3
    )
    assert block["summary"]["cycle_time_s"] == pytest.approx(rep.cycle_time_s, abs=1e-3)


def test_unsolved_poses_have_no_arm(planned):
    res, _ = planned
    rep = res.reach
    joints, status = rep.joints.copy(), rep.status.astype("<U16")
    joints[3] = np.nan
    status[3] = "unreachable"
    a = _arrays(arm_block(replace(rep, joints=joints, status=status), res.robot))
    assert not a["drawn"][3] and a["drawn"][[2, 4]].all()
    assert STATUSES[a["status"][3]] == "unreachable"
    assert (a["chain"][3] == 0).all() and np.isfinite(a["chain"]).all()


def test_samples_are_capped_and_keep_every_piece_s_ends():
    piece = np.repeat(np.arange(300), 40)  # 12 000 poses in 300 pieces
    idx = sample_poses(piece, 2000)
    assert len(idx) <= 2000 and (np.diff(idx) > 0).all() and idx[-1] == len(piece) - 1
    first = np.arange(300) * 40
    assert set(first) | set(first + 39) <= set(idx.tolist())
    assert np.diff(idx).max() <= 12  # the rest spread evenly
    many = np.arange(5000)  # more pieces than half the budget: evenly spaced only
    idx = sample_poses(many, 2000)
    assert len(idx) == 2000 and idx[0] == 0 and idx[-1] == 4999
    assert (sample_poses(piece[:100], 2000) == np.arange(100)).all()


def test_a_long_program_s_arm_stays_small(planned):
    """12 000+ poses: 2000 samples, the robot block under 350 kB of JSON."""
    res, _ = planned
    rep = res.reach
    k = 12_000 // rep.num_poses + 1
    piece = np.concatenate([rep.piece_index + i * (rep.piece_index.max() + 1) for i in range(k)])
    long = replace(
        rep,
        status=np.tile(rep.status, k),
        joints=np.tile(rep.joints, (k, 1)),
        pose_station=np.tile(rep.pose_station, k),
        piece_index=piece,
    )
    block = arm_block(long, res.robot)
    assert block["samples"] == MAX_SAMPLES and block["num_poses"] == long.num_poses
    size = len(json.dumps(block))
    assert size < 350_000, size


def test_the_view_drops_an_arm_that_does_not_fit_its_layer(planned, caplog):
    from paintnet.viz.view3d import Layer, build_view

    res, _ = planned
    block = arm_block(res.reach, res.robot)
    data = build_view([Layer("plan", res.program)], robot=block)
    assert data["robot"] is block
    other = build_view(
        [Layer("plan", Program.from_strokes(res.program.strokes()[:1]))], robot=block
    )
    assert other["robot"] is None and "robot arm not drawn" in caplog.text


@needs_chromium
def test_plan_report_plays_the_robot_arm(tmp_path, planned):
    """report.html of ``--cell auto``: status ok with the arm; at the end it is drawn at the
    last pose, its nozzle at the deposit point less the standoff (1 mm)."""
    res, out = planned
    page = out / "report.html"
    data = json.loads(_data_block(page.read_text()))
    robot = data["robot"]
    assert robot is not None and robot["samples"] == res.program.num_poses
    attrs, console, dom = _run_chromium(tmp_path, page, "#play=all&dump=robot")
    assert console == ""
    assert attrs["status"] == "ok" and int(attrs["robot-samples"]) == robot["samples"] > 0
    last = res.program.num_poses - 1
    assert attrs["robot-sample"] == str(last) and attrs["robot-status"] == res.reach.status[last]
    assert attrs["robot-station"] == str(res.reach.station_of_pose()[last])
    shown = json.loads(dom.split('<pre id="paintnet-robot"')[-1].split(">", 1)[1].split("<")[0])
    chain = np.array(shown["chain"])
    assert shown["pose"] == last and chain.shape == (robot["points"], 3)
    p = res.program.poses[last]
    d = p[3:] / np.linalg.norm(p[3:])
    assert np.linalg.norm(chain[-1] - (p[:3] - data["standoff_mm"] * d)) < 1.0
    # at the start the arm is at the first pose, from the first pose's station
    attrs0, _, _ = _run_chromium(tmp_path, page, "#play=start")
    assert attrs0["status"] == "ok" and attrs0["robot-sample"] == "0"
    assert attrs0["robot-station"] == str(res.reach.station_of_pose()[0])


@needs_chromium
def test_the_page_hides_an_unsolved_pose_s_arm_and_catches_a_broken_block(tmp_path, planned):
    from paintnet.viz.view3d import view_page

    _, out = planned
    data = json.loads(_data_block((out / "report.html").read_text()))
    robot = data["robot"]
    drawn = np.frombuffer(base64.b64decode(robot["drawn"]), dtype="<u1").copy()
    # the last two poses without a joint solution: no arm there (the gun's position at the
    # end may fall just short of the last pose, between the two)
    drawn[-2:] = 0
    hidden = dict(data, robot=dict(robot, drawn=base64.b64encode(drawn.tobytes()).decode()))
    page = tmp_path / "hidden.html"
    page.write_text(view_page(hidden))
    attrs, console, _ = _run_chromium(tmp_path, page, "#play=end")
    assert console == "" and attrs["status"] == "ok"
    assert attrs["robot-sample"] == "-1" and int(attrs["robot-samples"]) == robot["samples"]
    broken = dict(data, robot=dict(robot, samples=robot["samples"] + 1))
    page = tmp_path / "broken.html"
    page.write_text(view_page(broken))
    attrs, console, _ = _run_chromium(tmp_path, page, "#play=end")
    assert attrs["status"].startswith("error:") and "robot" in attrs["status"]
