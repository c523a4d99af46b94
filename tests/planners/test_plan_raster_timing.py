"""plan-raster records its program's timing in plan.json, and simulate reads it back."""

from __future__ import annotations

import json

import pytest
import trimesh

from paintnet.cli import main
from paintnet.io.trajectory import read_trajectory
from paintnet.program import Timing


def test_plan_json_states_the_constant_speed_it_was_sampled_at(tmp_path):
    part = tmp_path / "box.obj"
    trimesh.creation.box((600.0, 400.0, 300.0)).export(part)
    out = tmp_path / "plan"
    rc = main(["plan-raster", "--mesh", str(part), "--out", str(out), "--speed-mm-s", "300"])
    assert rc == 0
    plan = json.loads((out / "plan.json").read_text())
    timing = Timing.from_dict(plan["timing"])
    prog = read_trajectory(out / "trajectory.txt")
    assert timing == Timing.constant_speed(300.0)
    assert plan["cycle_time_s"] == pytest.approx(timing.cycle_time_s(prog))
    assert plan["cycle_time_s"] > timing.spray_time_s(prog)  # air moves between strokes
    # poses every 4 ms at 300 mm/s: per-pose at 4 ms is the same program
    assert Timing.per_pose(0.004).spray_time_s(prog) == pytest.approx(
        timing.spray_time_s(prog), rel=0.01
    )
    sim = tmp_path / "sim"
    args = ["simulate", "--mesh", str(part), "--trajectory", str(out / "trajectory.txt")]
    assert (
        main(
            [
                *args,
                "--timing-from",
                str(out / "plan.json"),
                "--no-png",
                "--max-edge-mm",
                "80",
                "--out",
                str(sim),
            ]
        )
        == 0
    )
    rep = json.loads((sim / "report.json").read_text())
    assert rep["timing"] == "constant-speed" and rep["gun_speed_mm_s"] == 300.0
