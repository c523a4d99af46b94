"""``paintnet view --reach``: reach.json read back (:func:`paintnet.robot.check.read_reach`), the
robot model rebuilt from it, and the page's arm equal to the in-memory check's; one-line
refusals of a file that cannot be the trajectory's check."""

from __future__ import annotations

import base64
import json
import re
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pinocchio")  # the robot model (the robot extra; CI has it)

import paintnet.robot as robot_pkg
from paintnet.cli import main
from paintnet.io.trajectory import write_trajectory
from paintnet.program import Program
from paintnet.robot.check import ReachReport, joints_for_file, joints_from_file, read_reach
from paintnet.robot.model import Gun, builtin_table, load_robot
from paintnet.robot.view import arm_block

ARRAYS = {
    "pose": "<u4", "piece": "<u4", "station": "<u2", "status": "<u1", "drawn": "<u1",
    "chain": "<f4",
}  # fmt: skip


def _box_program(n: int = 10) -> Program:
    """Two strokes on opposite faces (x = -500 and x = +500) of a 1000 mm long box: the hanger
    turns the part between them (one station of a 400 mm cube reaches as many of its poses as
    two, so the run assignment keeps one there)."""
    y = np.linspace(-150.0, 150.0, n)
    a = np.stack([np.full(n, -500.0), y, np.zeros(n), *np.tile([[1.0], [0], [0]], n)], axis=1)
    b = np.stack([np.full(n, 500.0), y, np.zeros(n), *np.tile([[-1.0], [0], [0]], n)], axis=1)
    return Program.from_strokes([a, b])


@pytest.fixture(scope="module")
def reached(tmp_path_factory):
    """``paintnet reach`` of the box program with the robot given as a DH table file, a hanger
    and 2 stations; the in-memory report of that very run is kept."""
    import trimesh

    d = tmp_path_factory.mktemp("reach")
    trimesh.creation.box((1000.0, 400.0, 400.0)).export(d / "part.obj")
    write_trajectory(d / "trajectory.txt", _box_program())
    (d / "arm.json").write_text(json.dumps(builtin_table("irb6640")))
    seen: list[ReachReport] = []
    real = robot_pkg.check_program

    def keep(*a, **k):
        seen.append(real(*a, **k))
        return seen[-1]

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(robot_pkg, "check_program", keep)
        rc = main(
            ["reach", "--trajectory", str(d / "trajectory.txt"), "--mesh", str(d / "part.obj"),
             "--robot", str(d / "arm.json"), "--positioner", "hanger", "--stations", "2",
             "--no-picture", "--out", str(d / "R")]
        )  # fmt: skip
    assert rc == 0 and len(seen) == 1
    return d, seen[0]


def _view(d: Path, reach: Path, out: Path, *extra: str) -> int:
    return main(
        ["view", "--mesh", str(d / "part.obj"), "--trajectory", str(d / "trajectory.txt"),
         "--reach", str(reach), "--out", str(out), *extra]
    )  # fmt: skip


def _page_robot(page: Path) -> dict:
    m = re.search(r'id="paintnet-view-data">(.*?)</script>', page.read_text(), re.S)
    assert m is not None
    return json.loads(m.group(1))["robot"]


def _decoded(block: dict) -> dict[str, np.ndarray]:
    return {k: np.frombuffer(base64.b64decode(block[k]), dtype=t) for k, t in ARRAYS.items()}


def test_reach_json_reads_back_to_the_report(reached):
    d, rep = reached
    assert rep.robot_source == str((d / "arm.json").resolve())
    assert len(rep.stations) > 1 and len(set(rep.station_of_pose().tolist())) > 1
    joints, status = rep.joints.copy(), rep.status.astype("<U16")
    joints[3], status[3] = np.nan, "unreachable"  # a pose without a solution reads back as NaN
    rep = replace(rep, joints=joints, status=status)
    back = ReachReport.from_dict(json.loads(json.dumps(rep.to_dict())))
    assert (back.status == rep.status).all()
    assert np.isnan(back.joints[3]).all()
    np.testing.assert_allclose(back.joints, rep.joints, atol=1e-6, rtol=0)  # 1e-4 deg in file
    assert back.stations == rep.stations and back.bases == rep.bases
    assert back.positioner == rep.positioner and back.config == rep.config
    assert (back.pose_station == rep.pose_station).all()
    assert (back.piece_index == rep.piece_index).all() and back.pieces() == rep.pieces()
    assert (back.stroke_station == rep.stroke_station).all()
    assert back.timing == rep.timing and back.robot_source == rep.robot_source
    assert back.joint_names == rep.joint_names and back.track_mm is None
    # the file paintnet reach wrote
    read = read_reach(d / "R" / "reach.json")
    assert (read.status == reached[1].status).all() and read.stations == rep.stations


def test_track_joints_go_back_to_mm_and_radians():
    q = np.array([[1234.5, 0.3, -1.2, 0.0, 2.0, -0.5, 1.0], [np.nan] * 7])
    back = joints_from_file(np.round(joints_for_file(q, True), 4), True)
    np.testing.assert_allclose(back[0], q[0], atol=1e-4)
    assert back[0, 0] == 1234.5 and np.isnan(back[1]).all()


def test_view_plays_the_arm_of_the_reach_check(reached, tmp_path):
    d, rep = reached
    out = tmp_path / "v.html"
    assert _view(d, d / "R" / "reach.json", out) == 0
    page = _page_robot(out)
    model = load_robot(str(d / "arm.json"), gun=Gun(300.0, 40.0, 0.0))
    want = arm_block(rep, model, "program")  # from the check's own joints, not the file's
    got, exp = _decoded(page), _decoded(want)
    for key in ("pose", "piece", "station", "status", "drawn"):
        assert (got[key] == exp[key]).all(), key
    np.testing.assert_allclose(got["chain"], exp["chain"], atol=0.02, rtol=0)
    solved = np.all(np.isfinite(rep.joints), axis=1)  # poses at a joint limit: no arm
    assert (got["drawn"].astype(bool) == solved).all() and page["samples"] == rep.num_poses
    plain = {k: v for k, v in want.items() if k not in ARRAYS and k != "summary"}
    assert {k: page[k] for k in plain} == plain
    assert page["summary"]["status_counts"] == want["summary"]["status_counts"]
    for key, value in want["summary"].items():
        if key != "status_counts":
            assert page["summary"][key] == pytest.approx(value, abs=1e-3), key


def test_view_with_before_and_simulate_names_its_layer(reached, tmp_path):
    d, _ = reached
    out = tmp_path / "s.html"
    assert _view(d, d / "R" / "reach.json", out, "--simulate") == 0
    assert _page_robot(out)["layer"] == "program"
    out = tmp_path / "b.html"
    before = ["--before", str(d / "trajectory.txt")]
    assert _view(d, d / "R" / "reach.json", out, *before) == 0
    m = re.search(r'id="paintnet-view-data">(.*?)</script>', out.read_text(), re.S)
    assert m is not None
    data = json.loads(m.group(1))
    assert data["robot"]["layer"] == data["layers"][0]["name"]  # the program, shown first


def _bad_files(d: Path, tmp: Path) -> dict[str, tuple[Path, str]]:
    """Each bad case: (the reach.json to give, what the message says)."""
    doc = json.loads((d / "R" / "reach.json").read_text())
    cases: dict[str, tuple[Path, str]] = {}

    def put(name: str, text: str, needle: str) -> None:
        (tmp / name).write_text(text)
        cases[name] = (tmp / name, needle)

    cases["missing"] = (tmp / "nowhere" / "reach.json", "no such reach.json")
    put("garbage.json", "{not json", "not JSON")
    put("other.json", json.dumps({"format": "paintnet-plan"}), "not a paintnet reach.json")
    put("summary.json", json.dumps({k: v for k, v in doc.items() if k != "poses"}), "per-pose")
    put("gone.json", json.dumps(dict(doc, robot_source=str(tmp / "gone.json.dh"))), "is gone")
    table = builtin_table("irb6640")
    table["joints"][1]["a_mm"] += 50.0  # the robot file edited since the check
    (tmp / "edited_arm.json").write_text(json.dumps(table))
    edited = dict(doc, robot_source=str(tmp / "edited_arm.json"))
    put("edited.json", json.dumps(edited), "robot file changed")
    legacy = {k: v for k, v in doc.items() if k != "robot_source"}  # before it was recorded
    put("legacy.json", json.dumps(dict(legacy, robot="my-arm")), "does not say which robot")
    return cases


@pytest.mark.parametrize(
    "case",
    ["missing", "garbage.json", "other.json", "summary.json", "gone.json", "edited.json",
     "legacy.json"],
)  # fmt: skip
def test_bad_reach_json_is_one_line(reached, tmp_path, capsys, case):
    d, _ = reached
    path, needle = _bad_files(d, tmp_path)[case]
    out = tmp_path / "out" / "v.html"
    rc = _view(d, path, out)
    err = capsys.readouterr().err.strip()
    assert rc == 2 and needle in err and "\n" not in err, err
    assert str(path) in err and not out.exists() and not out.parent.exists()


def test_a_reach_json_without_robot_source_of_a_built_in_robot_still_draws(reached, tmp_path):
    d, rep = reached
    doc = json.loads((d / "R" / "reach.json").read_text())
    del doc["robot_source"]  # the DH file is the built-in irb6640's table, named so
    (tmp_path / "old.json").write_text(json.dumps(doc))
    assert _view(d, tmp_path / "old.json", tmp_path / "v.html") == 0
    assert _page_robot(tmp_path / "v.html")["samples"] == rep.num_poses


def test_reach_of_another_program_or_a_png_is_refused(reached, tmp_path, capsys):
    d, _ = reached
    other = tmp_path / "d"
    shutil.copytree(d, other)
    prog = _box_program()
    write_trajectory(other / "trajectory.txt", Program.from_strokes(prog.strokes()[:1]))
    out = tmp_path / "v.html"
    assert _view(other, d / "R" / "reach.json", out) == 2
    err = capsys.readouterr().err.strip()
    assert "another program" in err and "checked 20 poses" in err and "\n" not in err
    assert str(d / "R" / "reach.json") in err and not out.exists()
    png = tmp_path / "v.png"
    assert _view(d, d / "R" / "reach.json", png) == 2
    err = capsys.readouterr().err.strip()
    assert "--reach" in err and ".html" in err and "\n" not in err and not png.exists()


def test_the_page_with_the_arm_loads_in_a_browser(reached, tmp_path):
    from tests.viz.test_view3d import CHROMIUM, _run_chromium

    if CHROMIUM is None:
        pytest.skip("chromium not installed (scripts/setup.sh --dev installs it)")
    d, rep = reached
    out = tmp_path / "v.html"
    assert _view(d, d / "R" / "reach.json", out) == 0
    attrs, console, _ = _run_chromium(tmp_path, out, "#play=end")
    assert console == "" and attrs["status"] == "ok"
    assert int(attrs["robot-samples"]) == rep.num_poses
    last = rep.num_poses - 1
    assert attrs["robot-sample"] == str(last) and attrs["robot-status"] == rep.status[last]
