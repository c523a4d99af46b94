"""Scanned and real-world meshes: duplicate faces, mixed winding, degenerate triangles, several
bodies, non-manifold edges — used with one warning, repaired where that is safe, refused only
with --strict-mesh; the simulator and the raster planner paint them like the clean part."""

from __future__ import annotations

import json
import logging

import numpy as np
import pytest
import trimesh

from paintnet.cli import main
from paintnet.errors import InputError
from paintnet.io.mesh import load_mesh, repair_mesh
from paintnet.io.trajectory import write_trajectory
from tests.helpers.mesh_corpus import MESSY_BOX_EXTENTS_MM as EXT
from tests.helpers.mesh_corpus import messy_box as _messy
from tests.helpers.tiny_dataset import box_program


def _box() -> trimesh.Trimesh:
    return trimesh.creation.box(extents=EXT)


def _is_consistent_outward(mesh: trimesh.Trimesh) -> bool:
    """The slow obvious check: every body watertight, consistently wound, positive volume."""
    bodies = mesh.split(only_watertight=False)
    return all(b.is_winding_consistent and b.is_watertight and b.volume > 0 for b in bodies)


def test_repair_drops_bad_faces_and_winds_every_body_outward():
    mesh = _messy()
    n_vertices = len(mesh.vertices)
    check = repair_mesh(mesh)
    assert check.duplicate_faces == 2 and check.degenerate_faces == 2
    assert check.inconsistent_edges > 0 and check.bodies == 2
    assert check.non_manifold_edges == 0
    assert len(mesh.faces) == 12 + 12 and len(mesh.vertices) == n_vertices  # file order kept
    assert _is_consistent_outward(mesh)
    assert repair_mesh(mesh).problems == []  # idempotent: nothing left to repair


@pytest.mark.parametrize("seed", range(4))
def test_repair_matches_the_clean_box(seed):
    mesh = _messy(seed)
    repair_mesh(mesh)
    first = trimesh.Trimesh(mesh.vertices, mesh.faces[:12], process=False)
    np.testing.assert_allclose(first.volume, np.prod(EXT), rtol=1e-9)
    np.testing.assert_allclose(first.area, _box().area, rtol=1e-9)


def test_messy_mesh_loads_with_one_warning_and_strict_refuses(tmp_path, caplog):
    path = tmp_path / "scan.ply"
    _messy().export(path)
    with caplog.at_level(logging.WARNING, logger="paintnet"):
        mesh = load_mesh(path)
    lines = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert len(lines) == 1
    assert "2 duplicate face(s)" in lines[0] and "2 zero-area face(s)" in lines[0]
    assert "opposite winding" in lines[0] and "--strict-mesh" in lines[0]
    assert mesh.metadata["paintnet"]["mesh_check"].two_sided
    with pytest.raises(InputError, match="strict-mesh"):
        load_mesh(path, strict=True)
    assert main(["inspect", str(path), "--strict-mesh"]) == 2


@pytest.fixture
def parts(tmp_path):
    _box().export(tmp_path / "clean.obj")
    _messy().export(tmp_path / "messy.obj")
    write_trajectory(tmp_path / "expert.txt", box_program(EXT))
    return tmp_path


def _simulate(parts, name: str, *extra: str) -> dict:
    out = parts / f"sim_{name}"
    rc = main(["simulate", "--mesh", str(parts / f"{name}.obj"), "--trajectory",
               str(parts / "expert.txt"), "--out", str(out), "--no-png", "--max-edge-mm", "30",
               *extra])  # fmt: skip
    assert rc == 0
    return json.loads((out / "report.json").read_text())


def test_simulate_paints_the_messy_mesh_like_the_clean_one(parts):
    clean, messy = _simulate(parts, "clean"), _simulate(parts, "messy")
    assert messy["params"]["two_sided"] is True  # orientation was not to be trusted
    # the big box gets the same film (mean over painted area); the small second body is never
    # sprayed and only adds area; the dropped duplicate faces are not counted twice
    area_clean, area_messy = clean["surface"]["area_mm2"], messy["surface"]["area_mm2"]
    np.testing.assert_allclose(area_messy - area_clean, 6 * 100.0**2, rtol=1e-6)
    for key in ("mean_film_um", "film_cv"):
        np.testing.assert_allclose(messy[key], clean[key], rtol=1e-3)
    assert main(["simulate", "--mesh", str(parts / "messy.obj"), "--trajectory",
                 str(parts / "expert.txt"), "--out", str(parts / "strict"),
                 "--strict-mesh"]) == 2  # fmt: skip


def test_plan_raster_on_the_messy_mesh(parts):
    for name in ("clean", "messy"):
        assert main(["plan-raster", "--mesh", str(parts / f"{name}.obj"),
                     "--out", str(parts / f"raster_{name}")]) == 0  # fmt: skip
    clean = json.loads((parts / "raster_clean" / "plan.json").read_text())
    messy = json.loads((parts / "raster_messy" / "plan.json").read_text())
    assert messy["num_poses"] >= clean["num_poses"] > 0  # the second body adds passes
    sim = main(["simulate", "--mesh", str(parts / "messy.obj"), "--trajectory",
                str(parts / "raster_messy" / "trajectory.txt"), "--out", str(parts / "rsim"),
                "--no-png", "--max-edge-mm", "30"])  # fmt: skip
    assert sim == 0
    report = json.loads((parts / "rsim" / "report.json").read_text())
    assert report["area_above_target_percent"] > 50  # the raster paints the messy part


def test_non_manifold_scan_through_simulate(tmp_path):
    """A fin glued to an edge of the box (three faces on one edge), as scans of thin parts have."""
    box = _box()
    v = np.asarray(box.vertices)
    f = np.asarray(box.faces)
    edge = f[0][:2]
    tip = v[edge].mean(axis=0) + [0.0, 0.0, 200.0]
    mesh = trimesh.Trimesh(np.vstack([v, tip]), np.vstack([f, [[edge[0], edge[1], len(v)]]]),
                           process=False)  # fmt: skip
    mesh.export(tmp_path / "fin.obj")
    write_trajectory(tmp_path / "expert.txt", box_program(EXT))
    out = tmp_path / "sim"
    assert main(["simulate", "--mesh", str(tmp_path / "fin.obj"), "--trajectory",
                 str(tmp_path / "expert.txt"), "--out", str(out), "--no-png",
                 "--max-edge-mm", "30"]) == 0  # fmt: skip
    assert json.loads((out / "report.json").read_text())["mean_film_um"] > 0
