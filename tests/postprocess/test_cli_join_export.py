"""``paintnet join`` and ``paintnet export`` end to end on small generated files."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh

from paintnet.cli import main
from paintnet.io.trajectory import read_trajectory, write_trajectory
from paintnet.program import Program
from tests.postprocess.synthetic_strokes import covered_strokes, expert_segments


@pytest.fixture
def predicted(tmp_path):
    """A shuffled single-segment trajectory.txt and a mesh whose max vertex distance is 900 mm."""
    segs, seg_stroke, norm = expert_segments(7)
    perm = np.random.default_rng(0).permutation(len(segs))
    pred = tmp_path / "pred"
    pred.mkdir()
    write_trajectory(
        pred / "trajectory.txt", Program.from_strokes(list(norm.poses_from_model(segs[perm])))
    )
    part = tmp_path / "part"
    part.mkdir()
    trimesh.creation.icosphere(subdivisions=1, radius=900.0).export(part / "part.obj")
    original = [norm.poses_from_model(s) for s in covered_strokes(segs, seg_stroke)]
    return pred / "trajectory.txt", part / "part.obj", original


def test_join_cli_rebuilds_strokes(predicted, tmp_path, capsys):
    seg_file, mesh, original = predicted
    out = tmp_path / "joined"
    assert main(["join", "--segments", str(seg_file), "--mesh", str(mesh), "--out", str(out)]) == 0
    joined = read_trajectory(out / "trajectory.txt")
    assert joined.num_strokes == len(original)
    for s in joined.strokes():
        # trajectory.txt stores angles in degrees: directions round-trip to ~1e-12.
        assert min(np.abs(o - s).max() if len(o) == len(s) else np.inf for o in original) < 1e-6
    info = json.loads((out / "join.json").read_text())
    assert info["num_strokes"] == len(original)
    assert abs(info["normalization"]["scale_mm"] - 900.0) < 1e-6
    # --scale-mm alone gives the same strokes (tau depends only on the scale).
    out2 = tmp_path / "joined2"
    assert main(["join", "--segments", str(seg_file), "--scale-mm", "900", "--out", str(out2)]) == 0
    np.testing.assert_allclose(
        read_trajectory(out2 / "trajectory.txt").poses, joined.poses, atol=1e-9
    )


def test_join_cli_rejects_bad_inputs(predicted, tmp_path, capsys):
    seg_file, mesh, _ = predicted
    assert main(["join", "--segments", str(seg_file), "--out", str(tmp_path / "o")]) == 2
    assert "--mesh" in capsys.readouterr().err
    (tmp_path / "in").mkdir()
    ragged = tmp_path / "in" / "ragged.txt"
    x = np.zeros((7, 6))
    x[:, 3] = 1
    write_trajectory(ragged, Program.from_strokes([x[:4], x[:3]]))
    assert (
        main(["join", "--segments", str(ragged), "--scale-mm", "900", "--out", str(tmp_path / "o")])
        == 2
    )
    err = capsys.readouterr().err
    assert "ragged.txt" in err and "same length" in err
    # Never writes into the input folder.
    assert (
        main(
            [
                "join",
                "--segments",
                str(seg_file),
                "--scale-mm",
                "900",
                "--out",
                str(seg_file.parent),
            ]
        )
        == 2
    )


def test_export_cli_all_formats_with_modifiers(predicted, tmp_path, capsys):
    seg_file, mesh, _ = predicted
    joined = tmp_path / "joined"
    main(["join", "--segments", str(seg_file), "--mesh", str(mesh), "--out", str(joined)])
    out = tmp_path / "programs"
    rc = main(
        ["export", "--trajectory", str(joined / "trajectory.txt"), "--format", "all", "--out", str(out),
         "--order", "--resample-mm", "20", "--clearance-mm", "50"]
    )  # fmt: skip
    assert rc == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(
        ["trajectory.txt", "program.csv", "program_strokes.csv", "program.json",
         "PaintNetProgram.mod", "PaintNetProgram.src", "PaintNetProgram.dat"]
    )  # fmt: skip
    doc = json.loads((out / "program.json").read_text())
    assert doc["num_strokes"] == read_trajectory(joined / "trajectory.txt").num_strokes
    one = tmp_path / "cell.mod"
    assert (
        main(
            [
                "export",
                "--trajectory",
                str(joined / "trajectory.txt"),
                "--format",
                "rapid",
                "--out",
                str(one),
            ]
        )
        == 0
    )
    assert one.read_text().startswith("MODULE cell")
    assert (
        main(
            [
                "export",
                "--trajectory",
                str(joined / "trajectory.txt"),
                "--format",
                "gcode",
                "--out",
                str(one),
            ]
        )
        == 2
    )
