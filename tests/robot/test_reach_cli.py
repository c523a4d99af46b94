"""`paintnet reach` end to end on a tiny program, and its one-line errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("pinocchio")

from paintnet.cli import main
from paintnet.io.trajectory import write_trajectory
from paintnet.program import Program, Timing


@pytest.fixture
def cell(tmp_path):
    import trimesh

    trimesh.creation.box((400.0, 400.0, 400.0)).export(tmp_path / "part.obj")
    n = 12
    p = np.stack([np.full(n, -200.0), np.linspace(-150, 150, n), np.zeros(n)], axis=1)
    d = np.tile([1.0, 0.0, 0.0], (n, 1))  # the x = -200 face, gun outside it
    write_trajectory(tmp_path / "trajectory.txt", Program.from_strokes([np.hstack([p, d])]))
    timing = {"timing": Timing.per_pose(0.1).to_dict()}
    (tmp_path / "prediction.json").write_text(json.dumps(timing))
    return tmp_path


def test_reach_writes_report_picture_and_joint_targets(cell, monkeypatch) -> None:
    monkeypatch.chdir(cell)
    rc = main(
        ["reach", "--trajectory", "trajectory.txt", "--mesh", "part.obj",
         "--base=-2000,0,-700,0", "--timing-from", "prediction.json", "--joint-targets", "rapid,krl",
         "--out", "reach"]
    )  # fmt: skip
    assert rc == 0
    rep = json.loads((cell / "reach" / "reach.json").read_text())
    assert rep["reachable_percent"] == 100.0 and rep["collision_poses"] == 0
    assert rep["timing"]["rule"] == "per-pose" and rep["cycle_time_s"] >= 1.1 - 1e-6
    assert rep["base"] == {"x_mm": -2000.0, "y_mm": 0.0, "z_mm": -700.0, "yaw_deg": 0.0}
    mod = (cell / "reach" / "joints_s0.mod").read_text()
    assert mod.count("CONST jointtarget") == 12 and mod.count("MoveAbsJ") == 12
    assert (cell / "reach" / "joints_s0.src").read_text().count("PTP {AXIS:") == 12
    pytest.importorskip("matplotlib")
    assert (cell / "reach" / "reach.png").stat().st_size > 1000


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--robot", "irb9999"], "unknown robot"),
        (["--base", "1,2,3"], "--base must be"),
        (["--timing-from", "trajectory.txt"], "timing"),
        (["--gun-angle-deg", "150"], "head angle"),
    ],
)
def test_reach_bad_input_is_one_line(cell, monkeypatch, capsys, extra, needle) -> None:
    monkeypatch.chdir(cell)
    rc = main(["reach", "--trajectory", "trajectory.txt", "--out", "r", *extra])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and needle in err and "\n" not in err


def test_reach_with_an_angled_gun_head_records_it(cell, monkeypatch) -> None:
    monkeypatch.chdir(cell)
    rc = main(
        ["reach", "--trajectory", "trajectory.txt", "--mesh", "part.obj",
         "--base=-2000,0,-700,0", "--gun-angle-deg", "90", "--no-picture", "--out", "reach90"]
    )  # fmt: skip
    assert rc == 0
    rep = json.loads((cell / "reach90" / "reach.json").read_text())
    assert rep["config"]["gun_angle_deg"] == 90.0
    assert rep["reachable_without_collision_percent"] == 100.0


def test_missing_robot_extra_names_it(cell, monkeypatch, capsys) -> None:
    import builtins

    real = builtins.__import__

    def no_pin(name, *a, **k):
        if name == "pinocchio":
            raise ImportError("No module named 'pinocchio'")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_pin)
    monkeypatch.chdir(cell)
    rc = main(["reach", "--trajectory", "trajectory.txt", "--base", "0,0,0,0", "--out", "r"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "paintnet[robot]" in err and "\n" not in err
