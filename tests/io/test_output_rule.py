"""Where paintnet may write: next to its inputs yes; inside a dataset tree or over an input, never."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
import trimesh

from paintnet.cli import main
from paintnet.errors import InputError
from paintnet.io.atomic import ensure_outside
from paintnet.io.layout import dataset_tree_of
from paintnet.io.trajectory import write_trajectory
from tests.helpers.tiny_dataset import box_program, write_box_dataset


@pytest.fixture
def work(tmp_path):
    """A user's folder: part.obj and expert.txt side by side, a generated dataset in data/."""
    ext = np.array([600.0, 400.0, 300.0])
    trimesh.creation.box(extents=ext).export(tmp_path / "part.obj")
    write_trajectory(tmp_path / "expert.txt", box_program(ext))
    write_box_dataset(tmp_path / "data", "boxes", n_train=2, n_test=1)
    return tmp_path


def test_dataset_trees_are_recognised(work):
    root, cat = work / "data", work / "data" / "boxes"
    assert dataset_tree_of(work) is None
    assert dataset_tree_of(work / "sim") is None
    assert dataset_tree_of(root) == root
    assert dataset_tree_of(root / "new") == root  # a folder that does not exist yet
    assert dataset_tree_of(cat) == root
    assert dataset_tree_of(cat / "boxes_000" / "out" / "x.txt") == root
    # a category folder on its own (no parent root around it) is a tree of its own
    lone = work / "lone"
    shutil.copytree(cat, lone / "boxes")
    assert dataset_tree_of(lone / "boxes" / "boxes_000") == lone


def test_writing_next_to_inputs_is_allowed(work):
    ensure_outside(work / "sim", [work / "part.obj", work / "expert.txt"])
    ensure_outside(work / "view.html", [work / "part.obj"])
    ensure_outside(work / "data_copy", [work / "data"])  # beside a dataset root


@pytest.mark.parametrize(
    "out",
    ["data", "data/pred", "data/boxes", "data/boxes/boxes_000", "data/boxes/boxes_000/sim"],
)
def test_never_inside_a_dataset_tree(work, out):
    with pytest.raises(InputError, match="dataset tree"):
        ensure_outside(work / out, [work / "part.obj"])


def test_never_over_an_input_file(work):
    with pytest.raises(InputError, match="overwrite the input file"):
        ensure_outside(work / "expert.txt", [work / "expert.txt"])
    with pytest.raises(InputError, match="overwrite the input file"):
        ensure_outside(work, [work / "expert.txt"], writes=("report.json", "expert.txt"))
    ensure_outside(work, [work / "expert.txt"], writes=("report.json",))


def _simulate(work, out, *extra):
    return main(
        ["simulate", "--mesh", str(work / "part.obj"), "--trajectory", str(work / "expert.txt"),
         "--out", str(out), "--no-png", "--max-edge-mm", "40", *extra]
    )  # fmt: skip


def test_commands_write_beside_their_inputs(work, monkeypatch, capsys):
    monkeypatch.chdir(work)
    assert _simulate(work, "sim") == 0 and (work / "sim" / "report.json").is_file()
    assert main(["plan-raster", "--mesh", "part.obj", "--out", "raster"]) == 0
    assert main(["view", "--trajectory", "expert.txt", "--out", "view.html"]) == 0
    assert (work / "view.html").is_file()
    # export into the trajectory's own folder, under another name
    traj = work / "raster" / "trajectory.txt"
    assert main(["export", "--trajectory", str(traj), "--format", "rapid",
                 "--out", str(work / "raster" / "p.mod")]) == 0  # fmt: skip
    assert (work / "raster" / "p.mod").is_file()


def test_commands_refuse_dataset_trees_and_overwrites(work, capsys):
    sample = work / "data" / "boxes" / "boxes_000"
    assert _simulate(work, sample / "sim") == 2
    assert "dataset tree" in capsys.readouterr().err
    assert not (sample / "sim").exists()
    traj = work / "expert.txt"
    before = traj.read_bytes()
    assert main(["export", "--trajectory", str(traj), "--format", "paintnet",
                 "--out", str(traj)]) == 2  # fmt: skip
    assert "overwrite the input file" in capsys.readouterr().err
    assert traj.read_bytes() == before
    # several formats into a folder: refused where one of them is the input trajectory.txt
    raster = work / "raster"
    raster.mkdir()
    shutil.copy(traj, raster / "trajectory.txt")
    assert main(["export", "--trajectory", str(raster / "trajectory.txt"), "--format", "all",
                 "--out", str(raster)]) == 2  # fmt: skip
    assert "overwrite the input file" in capsys.readouterr().err
    assert sorted(p.name for p in raster.iterdir()) == ["trajectory.txt"]  # nothing written
    # join writes trajectory.txt: refused in the folder of its own input trajectory.txt
    seg_dir = work / "segs"
    seg_dir.mkdir()
    seg = box_program(np.array([600.0, 400, 300]))
    write_trajectory(seg_dir / "trajectory.txt", seg)
    assert main(["join", "--segments", str(seg_dir / "trajectory.txt"), "--scale-mm", "900",
                 "--out", str(seg_dir)]) == 2  # fmt: skip
    assert "overwrite the input file" in capsys.readouterr().err
