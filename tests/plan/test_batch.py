"""A catalogue of parts (``paintnet plan --mesh`` with several files, a folder or a glob): the
inputs expanded, unique part folders, one row per part, failing parts as rows, the same bytes
from one process and from ``--workers 2``."""

from __future__ import annotations

import csv
import json
import sys

import pytest
import trimesh

from paintnet.errors import InputError
from paintnet.plan.batch import expand_meshes, is_catalogue, part_names

FAST = ["--no-sketch", "--no-report", "--format", "csv"]
BOXES = {
    "box_a": (200.0, 150.0, 80.0),
    "box_b": (180.0, 120.0, 100.0),
    "box_c": (250.0, 90.0, 60.0),
}


def tree_bytes(folder):
    """Every file under ``folder`` (path relative to it -> bytes)."""
    return {str(f.relative_to(folder)): f.read_bytes() for f in folder.rglob("*") if f.is_file()}


def read_rows(out):
    with open(out / "summary.csv", newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def parts(tmp_path_factory):
    """A folder of three small boxes, an empty STL, a mesh with a NaN vertex and a note."""
    d = tmp_path_factory.mktemp("parts")
    for name, size in BOXES.items():
        trimesh.creation.box(size).export(d / f"{name}.obj")
    (d / "empty.stl").write_text("solid empty\nendsolid empty\n")
    (d / "nan.obj").write_text("v 0 0 0\nv nan 0 0\nv 0 100 0\nv 0 0 100\nf 1 2 3\nf 1 3 4\n")
    (d / "notes.txt").write_text("not a part")
    return d


@pytest.fixture(scope="module")
def serial(parts, tmp_path_factory):
    """The folder planned in this process: (out folder, exit status, stderr lines)."""
    from paintnet.cli import main

    out = tmp_path_factory.mktemp("serial") / "plans"
    capture = pytest.MonkeyPatch()
    import io

    err = io.StringIO()
    capture.setattr(sys, "stderr", err)
    try:
        rc = main(["plan", "--mesh", str(parts), "--out", str(out), *FAST])
    finally:
        capture.undo()
    return out, rc, err.getvalue().splitlines()


def test_expand_meshes_files_folders_globs_in_order_each_once(tmp_path):
    (tmp_path / "sub").mkdir()
    for rel in ("b.stl", "a.obj", "c.PLY", "sub/d.obj", "readme.txt"):
        (tmp_path / rel).write_text("x")
    got = expand_meshes([str(tmp_path / "b.stl"), str(tmp_path), str(tmp_path / "*.obj")])
    # the file first, then the folder's mesh files sorted (no sub-folder, no .txt), each once
    assert [p.name for p in got] == ["b.stl", "a.obj", "c.PLY"]
    deep = expand_meshes([str(tmp_path / "**" / "*.obj")])
    assert [p.name for p in deep] == ["a.obj", "d.obj"]
    # a named file is kept even when missing: its row says so
    assert [p.name for p in expand_meshes([str(tmp_path / "gone.stl")])] == ["gone.stl"]
    (tmp_path / "none").mkdir()
    with pytest.raises(InputError, match="holds no mesh file"):
        expand_meshes([str(tmp_path / "none")])
    with pytest.raises(InputError, match="matches the glob"):
        expand_meshes([str(tmp_path / "*.step")])


def test_catalogue_or_single_part_layout(tmp_path):
    f = tmp_path / "part.obj"
    f.write_text("x")
    assert not is_catalogue([str(f)])
    assert is_catalogue([str(f), str(f)])
    assert is_catalogue([str(tmp_path)])
    assert is_catalogue([str(tmp_path / "*.obj")])


def test_part_names_unique_and_reproducible(tmp_path):
    paths = [tmp_path / "a" / "part.stl", tmp_path / "b" / "part.obj",
             tmp_path / "part-2.obj", tmp_path / "c" / "part.ply", tmp_path / "other.obj"]  # fmt: skip
    names = part_names(paths)
    assert names == ["part", "part-3", "part-2", "part-4", "other"]
    assert len(set(names)) == len(names)
    assert part_names(paths) == names


def test_a_folder_planned_one_row_per_part_failures_are_rows(serial, parts):
    out, rc, err = serial
    assert rc == 1  # two parts failed
    rows = read_rows(out)
    assert [r["part"] for r in rows] == ["box_a", "box_b", "box_c", "empty", "nan"]
    for r in rows[:3]:
        assert r["status"] == "ok" and r["error"] == ""
        assert float(r["paintable_above_target_percent"]) >= 99.0
        assert int(r["strokes"]) > 0 and float(r["seconds"]) > 0
        plan = json.loads((out / r["part"] / "plan.json").read_text())
        assert plan["final"]["strokes"] == int(r["strokes"])
        assert plan["seconds"] is None  # the run's seconds are in the summary only
        assert float(r["seconds_complete"]) > 0
        assert (out / r["part"] / "trajectory.txt").is_file()
        assert (out / r["part"] / "export").is_dir()
    for r, problem in zip(rows[3:], ("empty mesh", "nan or infinite"), strict=True):
        assert r["status"] == "failed" and r["strokes"] == ""
        assert r["error"].startswith(str(parts / f"{r['part']}.")), r["error"]
        assert problem in r["error"].lower() and "\n" not in r["error"]
        assert not (out / r["part"]).exists()
    md = (out / "summary.md").read_text()
    assert "3 of 5 parts planned, 2 failed" in md and md.count("| failed |") == 2
    done = [line for line in err if line.startswith("[")]
    assert len(done) == 5 and sum("FAILED" in line for line in done) == 2
    assert not list(out.glob(".*"))  # no temporary folder left behind


def test_two_workers_write_the_same_bytes(serial, parts, tmp_path):
    from paintnet.cli import main

    out = tmp_path / "plans"
    assert main(["plan", "--mesh", str(parts), "--out", str(out), *FAST, "--workers", "2"]) == 1
    a, b = tree_bytes(serial[0]), tree_bytes(out)
    assert sorted(a) == sorted(b)
    for k in a:
        if not k.startswith("summary"):
            assert a[k] == b[k], k
    keep = ("part", "status", "strokes", "paintable_above_target_percent", "film_cv", "error")
    ra, rb = read_rows(serial[0]), read_rows(out)
    assert [{k: r[k] for k in keep} for r in ra] == [{k: r[k] for k in keep} for r in rb]


def test_files_and_globs_on_the_command_line_and_a_missing_file(parts, tmp_path, capsys):
    from paintnet.cli import main

    out = tmp_path / "plans"
    argv = ["plan", "--mesh", str(parts / "box_c.obj"), str(parts / "box_?.obj"),
            str(tmp_path / "gone.stl"), "--out", str(out), *FAST, "--no-progress"]  # fmt: skip
    assert main(argv) == 1
    rows = read_rows(out)
    assert [r["part"] for r in rows] == ["box_c", "box_a", "box_b", "gone"]
    assert rows[3]["error"] == f"{tmp_path / 'gone.stl'}: mesh file not found"
    assert "3 of 4 parts planned, 1 failed" in capsys.readouterr().out


def test_planning_again_replaces_folders_and_a_part_that_now_fails_leaves_none(tmp_path):
    from paintnet.cli import main

    d = tmp_path / "parts"
    d.mkdir()
    for name in ("one", "two"):
        trimesh.creation.box((200.0, 150.0, 80.0)).export(d / f"{name}.obj")
    out = tmp_path / "plans"
    assert main(["plan", "--mesh", str(d), "--out", str(out), *FAST, "--no-progress"]) == 0
    (out / "one" / "stale.txt").write_text("from before")
    (d / "two.obj").write_text("v nan nan nan\n")
    assert main(["plan", "--mesh", str(d), "--out", str(out), *FAST, "--no-progress"]) == 1
    assert not (out / "one" / "stale.txt").exists() and (out / "one" / "plan.json").is_file()
    assert not (out / "two").exists()
    assert [r["status"] for r in read_rows(out)] == ["ok", "failed"]


def test_one_mesh_keeps_the_single_part_layout(parts, tmp_path):
    from paintnet.cli import main

    out = tmp_path / "plan"
    argv = ["plan", "--mesh", str(parts / "box_a.obj"), "--out", str(out), *FAST, "--no-progress"]
    assert main(argv) == 0
    assert isinstance(json.loads((out / "plan.json").read_text())["seconds"], dict)
    assert not (out / "summary.csv").exists() and not (out / "box_a").exists()


def test_catalogue_flag_errors_one_line_nothing_written(parts, tmp_path, capsys, monkeypatch):
    from paintnet.cli import main

    out = tmp_path / "plans"
    traj = tmp_path / "trajectory.txt"
    traj.write_text("0 0 0 0 0 1\n")
    cases = [
        (["--mesh", str(parts), "--sketch", str(traj)], "--sketch is one part's program"),
        (["--mesh", str(parts), "--no-sketch", "--reference", str(traj)], "--reference"),
        (["--mesh", str(parts / "box_a.obj"), "--no-sketch", "--ray", "local"], "--ray plans a"),
        (["--mesh", str(parts), "--no-sketch", "--out", str(parts / "box_a.obj")], "overwrite"),
    ]
    monkeypatch.setitem(sys.modules, "ray", None)  # as if the cluster extra were missing
    cases.append(
        (["--mesh", str(parts), "--no-sketch", "--ray", "local"], "pip install 'paintnet[cluster]'")
    )
    for argv, message in cases:
        if "--out" not in argv:
            argv = [*argv, "--out", str(out)]
        assert main(["plan", *argv, "--no-report"]) == 2, argv
        err = capsys.readouterr().err.strip()
        assert message in err and len(err.splitlines()) == 1, err
    assert not out.exists()
