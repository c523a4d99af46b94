"""The exports carry the program's timing: read CSV, JSON, RAPID and KRL back and rebuild it."""

from __future__ import annotations

import csv
import json
import re

import numpy as np
import pytest

from paintnet.export import export_programs
from paintnet.program import Program, Timing


@pytest.fixture
def program() -> Program:
    """Uneven spacing, a swing about an edge (deposit point still, gun turning), a held pose."""
    down = [0.0, 0.0, -1.0]
    tilt = [0.6, 0.0, -0.8]
    a = np.array(
        [
            [0, 0, 0, *down],
            [10, 0, 0, *down],
            [100, 0, 0, *down],
            [100, 0, 0, *tilt],  # swing: the nozzle moves 120 mm · 0.64 rad
            [100, 0, 0, *tilt],  # held
            [160, 0, 0, *tilt],
        ]
    )
    b = np.array([[0, 200, 0, *down], [-50, 200, 0, *down], [-50, 260, 0, *down]])
    return Program.from_strokes([a, b], [4, 9])


TIMINGS = [
    Timing.per_pose(0.05, air_speed_mm_s=800.0),
    Timing.constant_speed(250.0),
    # a planned program's speeds vary along its strokes (one per pose)
    Timing.per_pose_speed([100, 200, 300, 300, 150, 150, 400, 250, 250], air_speed_mm_s=900.0),
]


def _paint_intervals(program: Program, timing: Timing) -> np.ndarray:
    """Timed duration of each painting move; a nozzle move the timing gives no time (the swing
    at constant speed: the deposit point stands still) runs at the gun speed instead."""
    same = program.stroke_index[1:] == program.stroke_index[:-1]
    dur = timing.interval_durations_s(program)
    nozzle_mm = np.linalg.norm(np.diff(_nozzle(program), axis=0), axis=1)
    untimed = (dur == 0) & (nozzle_mm > 1e-3)
    dur[untimed] = nozzle_mm[untimed] / (timing.gun_speed_mm_s or timing.air_speed_mm_s)
    return dur[same]


@pytest.mark.parametrize("timing", TIMINGS)
def test_csv_and_json_pose_times_reproduce_the_timing(program, timing, tmp_path):
    export_programs(program, tmp_path, ["csv", "json"], timing=timing)
    rows = list(csv.DictReader((tmp_path / "program.csv").open()))
    t = np.array([float(r["t_s"]) for r in rows])
    np.testing.assert_allclose(t, timing.pose_times_s(program), atol=1e-6)
    assert np.all(np.diff(t) >= 0) and t[6] > t[5]  # increasing, also across the air move
    strokes = list(csv.DictReader((tmp_path / "program_strokes.csv").open()))
    assert [float(s["start_s"]) for s in strokes] == pytest.approx([t[0], t[6]], abs=1e-6)
    doc = json.loads((tmp_path / "program.json").read_text())
    assert Timing.from_dict(doc["timing"]) == timing
    np.testing.assert_allclose([p["t_s"] for p in doc["poses"]], t, atol=1e-6)
    assert doc["cycle_time_s"] == pytest.approx(timing.cycle_time_s(program), abs=1e-6)


def _nozzle(program: Program) -> np.ndarray:
    return program.poses[:, :3] - 120.0 * program.poses[:, 3:]


@pytest.mark.parametrize("timing", TIMINGS)
def test_rapid_moves_take_the_timed_durations(program, timing, tmp_path):
    (mod,) = export_programs(program, tmp_path, ["rapid"], timing=timing)
    text = mod.read_text()
    targets = {
        m[1]: np.array([float(v) for v in m[2].split(",")])
        for m in re.finditer(r"CONST robtarget (s\d+_p\d+) := \[\[([^\]]+)\]", text)
    }
    travel = float(re.search(r"vTravel := \[([\d.]+),", text)[1])
    assert travel == timing.air_speed_mm_s
    durations, prev = [], None
    for m in re.finditer(r"MoveL (\w+), (\[[^\]]+\]|vTravel(?:\\T:=[\d.]+)?), ", text):
        name, speed = m[1], m[2]
        if name.endswith(("_app", "_ret")) or name.endswith("_p0"):
            prev = targets.get(name)
            continue
        here = targets[name]
        if speed.startswith("["):
            durations.append(np.linalg.norm(here - prev) / float(speed[1:].split(",")[0]))
        else:
            durations.append(float(speed.split(":=")[1]) if "\\T" in speed else 0.0)
        prev = here
    np.testing.assert_allclose(durations, _paint_intervals(program, timing), rtol=2e-3, atol=2e-4)
    # every TCP position of the module is the nozzle of its pose
    np.testing.assert_allclose(
        [targets[f"s{k}_p{i}"] for k, n in enumerate([6, 3]) for i in range(n)],
        _nozzle(program),
        atol=1e-3,
    )


@pytest.mark.parametrize("timing", TIMINGS)
def test_krl_vel_cp_gives_the_timed_durations(program, timing, tmp_path):
    src = export_programs(program, tmp_path, ["krl"], timing=timing)[0].read_text()
    dat = (tmp_path / "PaintNetProgram.dat").read_text()
    assert float(re.search(r"VEL_TRAVEL=([\d.]+)", dat)[1]) * 1000 == timing.air_speed_mm_s
    durations, prev, vel, gun = [], None, None, False
    for line in src.splitlines():
        line = line.strip()
        if line.startswith("$VEL.CP = "):
            v = line.split("= ")[1]
            vel = None if v == "VEL_TRAVEL" else float(v) * 1000.0
        elif line.startswith("$OUT[GUN_OUT] = "):
            gun = line.endswith("TRUE")
            if not gun:
                prev = None
        elif line.startswith(("LIN", "PTP")):
            xyz = np.array([float(v) for v in re.findall(r"[XYZ] (-?[\d.]+)", line)])
            if gun and prev is not None:
                durations.append(np.linalg.norm(xyz - prev) / vel)
            prev = xyz
        elif line.startswith("WAIT SEC"):
            durations[-1] = float(line.split()[-1])  # the nozzle stood still for this long
    np.testing.assert_allclose(durations, _paint_intervals(program, timing), rtol=2e-3, atol=2e-4)


def test_export_cli_takes_the_timing_from_a_sidecar(program, tmp_path):
    from paintnet.cli import main
    from paintnet.io.trajectory import read_trajectory, write_trajectory

    write_trajectory(tmp_path / "trajectory.txt", program)
    side = tmp_path / "prediction.json"
    side.write_text(json.dumps({"timing": Timing.per_pose(0.02).to_dict()}))
    out = tmp_path / "out.csv"
    args = ["export", "--trajectory", str(tmp_path / "trajectory.txt"), "--format", "csv"]
    assert main([*args, "--out", str(out), "--timing-from", str(side)]) == 0
    t = [float(r["t_s"]) for r in csv.DictReader(out.open())]
    back = read_trajectory(tmp_path / "trajectory.txt")
    np.testing.assert_allclose(t, Timing.per_pose(0.02).pose_times_s(back), atol=1e-6)
    assert main([*args, "--out", str(tmp_path / "bad.csv"), "--timing", "per-pose"]) == 2
