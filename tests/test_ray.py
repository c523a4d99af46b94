"""``--ray local``: a catalogue of parts (``paintnet plan``) and a dataset (``paintnet
generate``) as Ray tasks give the same files as one process. One Ray instance of 2 CPUs for the
module (start-up is slow); skipped only where Ray is not installed (the cluster extra; CI has it
through dev)."""

from __future__ import annotations

import json

import pytest
import trimesh

ray = pytest.importorskip("ray")

FAST = ["--no-sketch", "--no-report", "--no-progress", "--format", "csv"]


def tree_bytes(folder):
    return {str(f.relative_to(folder)): f.read_bytes() for f in folder.rglob("*") if f.is_file()}


@pytest.fixture(scope="module", autouse=True)
def ray_instance():
    """The module's Ray instance; ``--ray local`` uses an instance already running."""
    ray.init(num_cpus=2, include_dashboard=False, logging_level="WARNING")
    yield
    ray.shutdown()


def test_plan_catalogue_on_ray_writes_what_one_process_writes(tmp_path):
    from paintnet.cli import main
    from paintnet.plan.batch import SUMMARY_FILES

    d = tmp_path / "parts"
    d.mkdir()
    for k, size in enumerate([(200.0, 150.0, 80.0), (180.0, 120.0, 100.0)]):
        trimesh.creation.box(size).export(d / f"box{k}.obj")
    (d / "broken.stl").write_text("solid x\nendsolid x\n")
    rc = {}
    for how, extra in (("serial", []), ("ray", ["--ray", "local"])):
        rc[how] = main(["plan", "--mesh", str(d), "--out", str(tmp_path / how), *FAST, *extra])
    assert rc == {"serial": 1, "ray": 1}
    a, b = tree_bytes(tmp_path / "serial"), tree_bytes(tmp_path / "ray")
    assert sorted(a) == sorted(b) and len(a) > 4
    for k in a:
        if k not in SUMMARY_FILES:
            assert a[k] == b[k], k
    assert json.loads(b["box0/plan.json"])["final"]["strokes"] > 0
    summary = (tmp_path / "ray" / "summary.csv").read_text().splitlines()
    assert [line.split(",")[0] for line in summary[1:]] == ["box0", "box1", "broken"]
    assert "broken.stl: empty mesh" in summary[3]
    assert ray.is_initialized()  # the instance the command found is left running


def test_generate_on_ray_writes_the_serial_bytes(tmp_path):
    from paintnet.cli import main

    base = ["generate", "--category", "mixed", "--num-samples", "4", "--seed", "3"]
    assert main([*base, "--out", str(tmp_path / "serial")]) == 0
    assert main([*base, "--out", str(tmp_path / "ray"), "--ray", "local"]) == 0
    a, b = tree_bytes(tmp_path / "serial"), tree_bytes(tmp_path / "ray")
    assert len(a) == 4 * 2 + 3  # 4 samples (mesh + trajectory), 2 split files, the record
    assert a == b
