"""Writing synthetic datasets: layout, determinism, regeneration, refusal, inspect, CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

from paintnet.cli import main
from paintnet.errors import InputError
from paintnet.io.inspect import inspect_path
from paintnet.io.layout import read_split, sample_paths
from paintnet.io.mesh import load_mesh
from paintnet.io.trajectory import read_trajectory
from paintnet.synth import generate_dataset, generate_sample
from paintnet.synth.generate import format_obj, write_sample


def tree_bytes(root):
    return {
        str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()
    }


@pytest.fixture(scope="module")
def small_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("synth")
    stats = generate_dataset(root, "windows", 5, seed=3)
    return root, stats


def test_layout_splits_and_read_back(small_root):
    root, stats = small_root
    train = read_split(root, "windows", "train")
    test = read_split(root, "windows", "test")
    assert len(train) == 4 and len(test) == 1 and not set(train) & set(test)
    assert stats.samples == 5 and stats.strokes_min >= 5
    for name in train + test:
        sp = sample_paths(root, "windows", name)
        mesh, program, expected_name = generate_sample("windows", 3, int(name[:4]))
        assert expected_name == name
        back = read_trajectory(sp.trajectory)
        assert np.array_equal(back.poses[:, :3], program.poses[:, :3])  # exact: µm-rounded
        assert np.abs(back.poses[:, 3:] - program.poses[:, 3:]).max() < 1e-9
        assert np.array_equal(back.stroke_index, program.stroke_index)
        m = load_mesh(sp.mesh)
        assert np.array_equal(m.vertices, mesh.vertices) and np.array_equal(m.faces, mesh.faces)
        assert m.is_watertight
    assert not [p for p in (root / "windows").iterdir() if p.name.startswith(".")]  # no temp left


def test_same_seed_gives_byte_identical_files_and_single_sample_regeneration(small_root, tmp_path):
    root, _ = small_root
    generate_dataset(tmp_path, "windows", 5, seed=3)
    assert tree_bytes(tmp_path) == tree_bytes(root)
    # one sample alone, from (seed, index), equals the same index of the full run
    mesh, program, name = generate_sample("windows", 3, 2)
    alone = tmp_path / "alone"
    alone.mkdir()
    write_sample(alone, name, mesh, program)
    assert tree_bytes(alone / name) == tree_bytes(root / "windows" / name)


def test_refuses_non_empty_category_unless_overwrite(tmp_path):
    generate_dataset(tmp_path, "cuboids", 2, seed=0)
    with pytest.raises(InputError, match="not empty"):
        generate_dataset(tmp_path, "cuboids", 2, seed=0)
    stats = generate_dataset(tmp_path, "cuboids", 1, seed=5, overwrite=True)
    names = json.loads((tmp_path / "cuboids" / "train_split.json").read_text())
    names += json.loads((tmp_path / "cuboids" / "test_split.json").read_text())
    assert stats.samples == 1 and len(names) == 1
    assert sorted(p.name for p in (tmp_path / "cuboids").iterdir() if p.is_dir()) == names


def test_inspect_reads_a_generated_dataset(small_root):
    root, _ = small_root
    rep = inspect_path(root)
    text = json.dumps(rep, default=str)
    assert "windows" in text and "scale_factor_mm" in text


def test_obj_text_is_plain_and_in_vertex_order():
    mesh, _, _ = generate_sample("cuboids", 0, 0)
    lines = format_obj(mesh).splitlines()
    assert sum(ln.startswith("v ") for ln in lines) == len(mesh.vertices)
    assert sum(ln.startswith("f ") for ln in lines) == len(mesh.faces)


def test_cli_generate_all_and_rejects_bad_input(tmp_path, capsys):
    assert (
        main(
            [
                "generate",
                "--category",
                "all",
                "--num-samples",
                "1",
                "--seed",
                "1",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    for c in ("cuboids", "windows", "shelves", "containers"):
        assert c in out and (tmp_path / c / "train_split.json").is_file()
    assert (
        main(["generate", "--category", "cuboids", "--num-samples", "1", "--out", str(tmp_path)])
        == 2
    )
    assert "not empty" in capsys.readouterr().err
    assert (
        main(
            [
                "generate",
                "--category",
                "cuboids",
                "--num-samples",
                "0",
                "--out",
                str(tmp_path / "x"),
            ]
        )
        == 2
    )
    assert (
        main(
            [
                "generate",
                "--category",
                "cuboids",
                "--num-samples",
                "1",
                "--dt-s",
                "-1",
                "--out",
                str(tmp_path / "y"),
            ]
        )
        == 2
    )
