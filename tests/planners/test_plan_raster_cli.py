"""``paintnet plan-raster``: files written, input files protected, bad inputs exit 2."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh

from paintnet.cli import main
from paintnet.io.trajectory import read_trajectory


@pytest.fixture
def box_path(tmp_path):
    d = tmp_path / "parts"
    d.mkdir()
    p = d / "box.obj"
    trimesh.creation.box((600.0, 400.0, 300.0)).export(p)
    return p


def test_cli_writes_trajectory_and_plan(tmp_path, box_path, capsys):
    out = tmp_path / "plan"
    rc = main(["plan-raster", "--mesh", str(box_path), "--out", str(out), "--spacing-mm", "80"])
    assert rc == 0
    prog = read_trajectory(out / "trajectory.txt")
    plan = json.loads((out / "plan.json").read_text())
    assert plan["num_strokes"] == prog.num_strokes == 6
    assert plan["num_poses"] == prog.num_poses
    assert plan["config"]["spacing_mm"] == 80.0 and plan["pass_spacing_mm"] == 80.0
    np.testing.assert_allclose(plan["duration_s"], prog.num_poses * 0.004)
    np.testing.assert_allclose(
        plan["path_length_mm"], prog.stroke_path_lengths_mm().sum(), rtol=1e-9
    )
    assert [s["passes"] for s in plan["sides"]] == [4, 4, 4, 4, 5, 5]
    np.testing.assert_allclose(np.linalg.norm(prog.poses[:, 3:], axis=1), 1.0, atol=1e-9)
    assert "6 strokes" in capsys.readouterr().out
    # run twice: same result, files replaced atomically
    assert (
        main(["plan-raster", "--mesh", str(box_path), "--out", str(out), "--spacing-mm", "80"]) == 0
    )
    np.testing.assert_allclose(read_trajectory(out / "trajectory.txt").poses, prog.poses)


def test_cli_no_link_gives_one_stroke_per_pass(tmp_path, box_path):
    out = tmp_path / "plan"
    assert main(["plan-raster", "--mesh", str(box_path), "--out", str(out), "--no-link"]) == 0
    plan = json.loads((out / "plan.json").read_text())
    assert plan["num_strokes"] == sum(s["passes"] for s in plan["sides"])


def test_cli_writes_beside_its_input_but_never_over_it(box_path, capsys):
    rc = main(["plan-raster", "--mesh", str(box_path), "--out", str(box_path.parent / "out")])
    assert rc == 0 and (box_path.parent / "out" / "trajectory.txt").is_file()
    before = box_path.read_bytes()
    rc = main(["plan-raster", "--mesh", str(box_path), "--out", str(box_path)])
    assert rc == 2
    assert "refusing to overwrite the input file" in capsys.readouterr().err
    assert box_path.read_bytes() == before


@pytest.mark.parametrize(
    "name, content",
    [("empty.obj", ""), ("garbage.obj", "this is not a mesh\n"), ("part.txt", "1 2 3\n")],
)
def test_cli_bad_mesh_exits_2(tmp_path, capsys, name, content):
    src = tmp_path / "in"
    src.mkdir()
    (src / name).write_text(content)
    out = tmp_path / "out"
    rc = main(["plan-raster", "--mesh", str(src / name), "--out", str(out)])
    assert rc == 2
    err = capsys.readouterr().err
    assert "error" in err and name in err
    assert not (out / "trajectory.txt").exists()


def test_cli_bad_parameter_exits_2(tmp_path, box_path, capsys):
    rc = main(
        ["plan-raster", "--mesh", str(box_path), "--out", str(tmp_path / "o"), "--overlap", "1.5"]
    )
    assert rc == 2
    assert "overlap" in capsys.readouterr().err
