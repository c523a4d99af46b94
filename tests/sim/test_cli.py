"""``paintnet simulate`` writes its files, keeps them consistent, and refuses bad inputs."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh

from paintnet.cli import main
from paintnet.io.trajectory import write_trajectory
from paintnet.program import Program

from .geometry import line_stroke


@pytest.fixture()
def inputs(tmp_path):
    data = tmp_path / "data"
    data.mkdir()
    box = trimesh.creation.box(extents=(600, 400, 200))
    box.export(data / "part.obj")
    top = [line_stroke(-350, 350, y, 20, z=100) for y in (-100, 0, 100)]
    write_trajectory(data / "expert.txt", Program.from_strokes(top))
    write_trajectory(data / "pred.txt", Program.from_strokes(top[:2]))
    return data


def test_simulate_writes_report_thickness_ply_and_png(inputs, tmp_path, capsys):
    out = tmp_path / "out"
    rc = main(
        [
            "simulate",
            "--mesh",
            str(inputs / "part.obj"),
            "--trajectory",
            str(inputs / "pred.txt"),
            "--reference",
            str(inputs / "expert.txt"),
            "--out",
            str(out),
            "--max-edge-mm",
            "80",
        ]
    )
    assert rc == 0
    report = json.loads((out / "report.json").read_text())
    for key in ("pc_percent", "pc_area_percent", "mean_film_um", "film_cv", "overspray_percent"):
        assert report[key] is not None
    assert 0 < report["pc_percent"] < 100
    assert report["params"]["max_edge_mm"] == 80.0
    mesh = trimesh.load(inputs / "part.obj", process=False, force="mesh")
    t = np.load(out / "thickness.npy")
    assert t.shape == (len(mesh.vertices),)
    t_eval = np.load(out / "thickness_eval.npy")
    np.testing.assert_array_equal(t_eval[: len(t)], t)
    ply = trimesh.load(out / "coverage.ply", process=False)
    assert len(ply.vertices) == len(t_eval)
    np.testing.assert_allclose(ply.vertices[: len(t)], mesh.vertices, atol=1e-3)
    stored = ply.metadata["_ply_raw"]["vertex"]["data"]["thickness_um"]
    np.testing.assert_allclose(stored, t_eval, rtol=1e-6, atol=1e-5)
    painted = t_eval > 1e-8
    assert (ply.visual.vertex_colors[painted, 0] < ply.visual.vertex_colors[painted, 1]).any()
    assert (out / "coverage.png").stat().st_size > 10_000
    assert json.loads(capsys.readouterr().out)["pc_percent"] == report["pc_percent"]


def test_simulate_without_reference_and_bad_inputs(inputs, tmp_path, capsys):
    out = tmp_path / "solo"
    args = [
        "simulate",
        "--mesh",
        str(inputs / "part.obj"),
        "--trajectory",
        str(inputs / "pred.txt"),
    ]
    assert main([*args, "--out", str(out), "--no-png"]) == 0
    report = json.loads((out / "report.json").read_text())
    assert report["pc_percent"] is None and report["mean_film_um"] > 0
    assert not (out / "coverage.png").exists()
    assert main([*args, "--out", str(inputs / "beside"), "--no-png"]) == 0  # next to the inputs
    assert main([*args, "--out", str(inputs / "part.obj")]) == 2  # never over an input file
    assert main([*args, "--out", str(out), "--beta", "0.5"]) == 2
    (inputs / "broken.txt").write_text("X;Y;Z;A;B;C;strokeId\n1;2;oops\n")
    bad = [
        "simulate",
        "--mesh",
        str(inputs / "part.obj"),
        "--trajectory",
        str(inputs / "broken.txt"),
    ]
    assert main([*bad, "--out", str(out)]) == 2
    assert "error" in capsys.readouterr().err
