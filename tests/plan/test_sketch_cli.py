"""``paintnet plan --sketch TRAJECTORY.txt``: a given program as the sketch; bad files refused in
one line naming the file, with nothing written."""

from __future__ import annotations

import json

import numpy as np
import pytest

from paintnet.io.trajectory import write_trajectory
from paintnet.program import Program


@pytest.fixture(scope="module")
def part(tmp_path_factory):
    """A generated cuboid (OBJ) and its expert program (trajectory.txt)."""
    from paintnet.synth import generate_sample
    from paintnet.synth.generate import format_obj

    d = tmp_path_factory.mktemp("part")
    mesh, expert, _ = generate_sample("cuboids", 0, 0)
    (d / "part.obj").write_text(format_obj(mesh))
    write_trajectory(d / "trajectory.txt", expert)
    return d / "part.obj", d / "trajectory.txt", expert


def test_plan_from_an_expert_trajectory(tmp_path, part, capsys):
    from paintnet.cli import main
    from paintnet.optional import available

    mesh, sketch, expert = part
    out = tmp_path / "plan"
    argv = ["plan", "--mesh", str(mesh), "--sketch", str(sketch), "--out", str(out),
            "--no-baseline", "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    plan = json.loads((out / "plan.json").read_text())
    assert plan["inputs"]["sketch"] == str(sketch.resolve())
    assert plan["sketch"]["strokes"] == expert.num_strokes  # the file's program is the sketch
    assert plan["final"]["paintable_above_target_percent"] >= 95.0
    style = plan["style"]  # the expert is given back: its poses, strokes and time
    assert 0.9 <= style["sketch_time_share"] <= 1.0 and 0.0 <= style["pcd_to_sketch"] < 5.0
    assert style["strokes"]["total"] == len(plan["strokes"])
    assert style["strokes"]["sketch"] == expert.num_strokes
    assert (out / "trajectory.txt").is_file() and "plan:" in capsys.readouterr().out
    if available("matplotlib"):
        page = (out / "report.html").read_text()
        assert "sketch (given program)" in page and "spray time on sketch strokes" in page


def test_seed_passes_flag_reaches_the_plan(tmp_path, part):
    from paintnet.cli import main

    mesh, sketch, _ = part
    out = tmp_path / "seeded"
    argv = ["plan", "--mesh", str(mesh), "--sketch", str(sketch), "--out", str(out),
            "--no-baseline", "--no-progress", "--no-report", "--seed-passes"]  # fmt: skip
    assert main(argv) == 0
    plan = json.loads((out / "plan.json").read_text())
    assert plan["config"]["complete"]["seed_passes"] is True
    assert plan["final"]["paintable_above_target_percent"] >= 95.0


def _problems(capsys) -> list[str]:
    """stderr without the INFO log lines (loading the mesh states its units)."""
    return [ln for ln in capsys.readouterr().err.splitlines() if not ln.startswith("INFO ")]


def test_bad_sketch_inputs_one_line_naming_the_file_nothing_written(tmp_path, part, capsys):
    from paintnet.cli import main

    mesh, good, expert = part
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "empty.txt").write_text("")
    (bad / "part.stl").write_text("solid part\nfacet normal 0 0 1\nendsolid part\n")  # not PaintNet
    nan = good.read_text().splitlines()
    nan[5] = "1.0;nan;3.0;0;0;0;0"
    (bad / "nan.txt").write_text("\n".join(nan) + "\n")
    far = expert.with_poses(expert.poses + np.array([5000.0, 0, 0, 0, 0, 0]))
    write_trajectory(bad / "far.txt", far)
    cases = {
        str(bad / "missing.txt"): "not found",
        str(bad / "empty.txt"): "no poses",
        str(bad / "part.stl"): "columns",
        str(bad / "nan.txt"): "NaN",
        str(bad / "far.txt"): "more than 1 m",
    }
    out = tmp_path / "out"
    common = ["plan", "--mesh", str(mesh), "--out", str(out), "--no-progress"]
    for path, problem in cases.items():
        capsys.readouterr()
        assert main([*common, "--sketch", path]) == 2, path
        err = _problems(capsys)
        assert len(err) == 1 and path in err[0] and problem in err[0], err
        assert not out.exists(), path
    for extra, problem in (
        (["--checkpoint", str(tmp_path / "run")], "not both"),
        (["--no-sketch"], "--no-sketch"),
    ):
        assert main([*common, "--sketch", str(good), *extra]) == 2
        err = _problems(capsys)
        assert len(err) == 1 and problem in err[0] and "--sketch" in err[0], err
        assert not out.exists()
    # --out the sketch's own folder would overwrite it with the plan's trajectory.txt
    before = good.read_text()
    assert main(["plan", "--mesh", str(mesh), "--sketch", str(good), "--out", str(good.parent),
                 "--no-progress"]) == 2  # fmt: skip
    assert "overwrite" in capsys.readouterr().err and good.read_text() == before
    assert not (good.parent / "plan.json").exists()


def test_no_model_and_no_sketch_names_all_three_choices(tmp_path, part, capsys, monkeypatch):
    """Without a shipped model installed (the default sketch source), one line names them."""
    from paintnet.cli import main
    from paintnet.model import shipped

    monkeypatch.setattr(shipped, "REGISTRY", tmp_path / "no-registry" / "models.json")
    mesh, _, _ = part
    assert main(["plan", "--mesh", str(mesh), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "give --checkpoint RUN, --sketch TRAJECTORY.txt, or --no-sketch" in err
    assert not (tmp_path / "o").exists()


def test_check_sketch_near_part_bounds(box):
    """Refused only when even the sampled distance minus the spacing exceeds 1 m: a pose 0.9 m
    off a face passes, 1.2 m off every face fails; cheap on a big mesh."""
    from paintnet.errors import InputError
    from paintnet.plan.sketch import SAMPLE_SPACING_MM, check_sketch_near_part, surface_samples

    def one_pose(z: float) -> Program:
        return Program(
            np.array([[0.0, 0.0, z, 0.0, 0.0, -1.0]]), np.zeros(1, int), np.zeros(1, int)
        )

    top = box.bounds[1, 2]
    check_sketch_near_part(one_pose(top + 900.0), box, "near.txt")
    with pytest.raises(InputError, match=r"far\.txt: every pose"):
        check_sketch_near_part(one_pose(top + 1200.0), box, "far.txt")
    # every surface point lies within the spacing of a sample (the bound the check relies on)
    import trimesh
    from scipy.spatial import cKDTree

    pts = surface_samples(box.vertices, box.faces, SAMPLE_SPACING_MM)
    probe = trimesh.sample.sample_surface(box, 2000, seed=0)[0]
    assert cKDTree(pts).query(probe)[0].max() <= SAMPLE_SPACING_MM
