"""``paintnet simulate --timing``: the rule, its value and the spray time land in report.json."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh

from paintnet.cli import main
from paintnet.io.trajectory import write_trajectory
from paintnet.program import Program, Timing

from .geometry import line_stroke


@pytest.fixture()
def files(tmp_path):
    data = tmp_path / "data"
    data.mkdir()
    trimesh.creation.box(extents=(600, 400, 200)).export(data / "part.obj")
    top = [line_stroke(-300, 300, y, 21, z=100) for y in (-100, 0, 100)]
    write_trajectory(data / "pred.txt", Program.from_strokes(top))
    side = {"name": "part", "timing": Timing.per_pose(0.05).to_dict()}
    (data / "prediction.json").write_text(json.dumps(side))
    return data


def _run(files, out, *extra):
    args = ["simulate", "--mesh", str(files / "part.obj"), "--trajectory", str(files / "pred.txt")]
    rc = main([*args, "--out", str(out), "--no-png", "--max-edge-mm", "60", *extra])
    return rc, (json.loads((out / "report.json").read_text()) if rc == 0 else None)


def test_report_states_the_timing_and_per_pose_matches_the_implied_speed(files, tmp_path):
    rc, const = _run(files, tmp_path / "c")
    assert rc == 0
    assert const["timing"] == "constant-speed" and const["gun_speed_mm_s"] == 400.0
    assert "seconds_per_pose" not in const
    assert const["spray_time_s"] == pytest.approx(3 * 600 / 400)
    rc, pp = _run(files, tmp_path / "p", "--timing", "per-pose", "--seconds-per-pose", "0.05")
    assert rc == 0
    assert pp["timing"] == "per-pose" and pp["seconds_per_pose"] == 0.05
    assert pp["spray_time_s"] == pytest.approx(3 * 20 * 0.05)
    assert pp["cycle_time_s"] > pp["spray_time_s"]  # two air moves
    # 600 mm in 20 × 0.05 s is 600 mm/s: the same film as constant speed at 600 mm/s
    rc, c600 = _run(files, tmp_path / "c600", "--gun-speed-mm-s", "600")
    a = np.load(tmp_path / "p" / "thickness.npy")
    b = np.load(tmp_path / "c600" / "thickness.npy")
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9)
    assert pp["mean_film_um"] == pytest.approx(const["mean_film_um"] * 400 / 600)


def test_timing_from_a_sidecar(files, tmp_path):
    rc, rep = _run(files, tmp_path / "f", "--timing-from", str(files / "prediction.json"))
    assert rc == 0 and rep["timing"] == "per-pose" and rep["seconds_per_pose"] == 0.05
    rc, rep = _run(
        files,
        tmp_path / "g",
        "--timing",
        "per-pose",
        "--timing-from",
        str(files / "prediction.json"),
    )
    assert rc == 0 and rep["seconds_per_pose"] == 0.05
    # an explicit rule wins over the file's
    rc, rep = _run(
        files,
        tmp_path / "h",
        "--timing",
        "constant-speed",
        "--timing-from",
        str(files / "prediction.json"),
    )
    assert rc == 0 and rep["timing"] == "constant-speed"


def test_reference_runs_per_pose_at_the_recording_interval(files, tmp_path):
    ref = ["--reference", str(files / "pred.txt"), "--timing", "per-pose", "--seconds-per-pose"]
    rc, rep = _run(files, tmp_path / "r", *ref, "0.004")
    assert rc == 0
    assert rep["metrics"]["reference"]["timing"] == "per-pose"
    assert rep["metrics"]["reference"]["seconds_per_pose"] == 0.004
    assert rep["pc_percent"] == pytest.approx(100.0)  # the same program and timing
    rc, rep = _run(files, tmp_path / "s", *ref, "0.008", "--reference-timing", "constant-speed")
    assert rc == 0 and rep["metrics"]["reference"]["timing"] == "constant-speed"


@pytest.mark.parametrize(
    "extra",
    [
        ["--timing", "per-pose"],  # no seconds per pose anywhere
        ["--seconds-per-pose", "0.1"],  # constant speed takes no seconds per pose
        ["--timing", "per-pose", "--seconds-per-pose", "0"],
        ["--timing-from", "missing.json"],
    ],
)
def test_bad_timing_options_exit_2(files, tmp_path, extra, capsys):
    extra = [str(files / e) if e.endswith(".json") else e for e in extra]
    rc, _ = _run(files, tmp_path / "x", *extra)
    assert rc == 2
    assert "error" in capsys.readouterr().err
