import logging

import numpy as np
import pytest
import trimesh

from paintnet.errors import InputError
from paintnet.io.mesh import load_mesh, load_point_cloud


@pytest.mark.parametrize("suffix", [".obj", ".ply", ".stl"])
def test_meshes_load_without_reordering(tmp_path, suffix):
    mesh = trimesh.creation.icosphere(subdivisions=2, radius=400.0)
    perm = np.random.default_rng(0).permutation(len(mesh.vertices))
    inv = np.argsort(perm)
    shuffled = trimesh.Trimesh(mesh.vertices[perm], inv[mesh.faces], process=False)
    f = tmp_path / f"part{suffix}"
    shuffled.export(f)
    back = load_mesh(f)
    if suffix != ".stl":  # STL stores triangles, not an indexed vertex list
        np.testing.assert_allclose(back.vertices, shuffled.vertices, atol=1e-4)
    assert len(back.faces) == len(mesh.faces)


def test_bad_meshes(tmp_path, caplog):
    empty = tmp_path / "empty.obj"
    empty.write_text("# nothing\n")
    with pytest.raises(InputError, match="empty|no triangle"):
        load_mesh(empty)
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv nan 0 0\nf 1 2 4\n")
    with pytest.raises(InputError):
        load_mesh(bad)
    with pytest.raises(InputError, match="not found"):
        load_mesh(tmp_path / "missing.obj")
    (tmp_path / "x.fbx").write_text("x")
    with pytest.raises(InputError, match="unsupported"):
        load_mesh(tmp_path / "x.fbx")
    metres = tmp_path / "metres.obj"
    trimesh.creation.box(extents=[1.0, 0.5, 0.4]).export(metres)
    with caplog.at_level(logging.WARNING):
        load_mesh(metres)
    assert "millimetres" in caplog.text and "metres" in caplog.text


def test_non_manifold_mesh_is_used_with_a_warning_and_refused_when_strict(
    tmp_path, monkeypatch, caplog
):
    # three triangles on one edge (0-1): a "book" that no surface can be
    v = np.array([[0, 0, 0], [100, 0, 0], [50, 80, 0], [50, -80, 0], [50, 0, 80]], float)
    f = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])
    path = tmp_path / "book.obj"
    trimesh.Trimesh(v, f, process=False).export(path)
    with caplog.at_level(logging.WARNING):
        assert len(load_mesh(path).faces) == 3
    warning = [r.getMessage() for r in caplog.records if "non-manifold" in r.getMessage()]
    assert len(warning) == 1 and "\n" not in warning[0]
    assert "1 edge(s) shared by more than two faces" in warning[0]
    assert "both sides" in warning[0] and "--strict-mesh" in warning[0]
    with pytest.raises(InputError, match="non-manifold.*strict-mesh"):
        load_mesh(path, strict=True)
    # the hidden override is gone: it neither unlocks nor changes anything
    monkeypatch.setenv("PAINTNET_ALLOW_NON_MANIFOLD", "1")
    with pytest.raises(InputError, match="non-manifold"):
        load_mesh(path, strict=True)


def test_point_clouds(tmp_path):
    pts = np.random.default_rng(0).uniform(-500, 500, (100, 3))
    np.save(tmp_path / "c.npy", pts)
    np.savetxt(tmp_path / "c.xyz", pts)
    np.testing.assert_allclose(load_point_cloud(tmp_path / "c.npy"), pts)
    np.testing.assert_allclose(load_point_cloud(tmp_path / "c.xyz"), pts)
    trimesh.PointCloud(pts).export(tmp_path / "c.ply")
    np.testing.assert_allclose(load_point_cloud(tmp_path / "c.ply"), pts, atol=1e-4)
    np.save(tmp_path / "bad.npy", np.array([[1.0, np.nan, 0.0]]))
    with pytest.raises(InputError, match="NaN"):
        load_point_cloud(tmp_path / "bad.npy")
    np.save(tmp_path / "flat.npy", np.zeros(5))
    with pytest.raises(InputError, match="shape"):
        load_point_cloud(tmp_path / "flat.npy")


def test_a_file_without_triangles_says_why(tmp_path):
    """Empty, a truncated binary STL and a point cloud are refused with what is wrong, not as
    'empty mesh (0 vertices, 0 faces)' (issue 25's corpus, tests/io/test_mesh_corpus.py)."""
    (tmp_path / "empty.stl").write_bytes(b"")
    with pytest.raises(InputError, match=r"empty file \(0 bytes\)"):
        load_mesh(tmp_path / "empty.stl")
    raw = trimesh.exchange.stl.export_stl(trimesh.creation.box(extents=[300.0, 200.0, 100.0]))
    (tmp_path / "cut.stl").write_bytes(raw[:300])
    with pytest.raises(InputError, match=r"truncated.*promises 12 triangles.*has 300 bytes"):
        load_mesh(tmp_path / "cut.stl")
    pts = np.random.default_rng(0).uniform(0, 300, (40, 3))
    (tmp_path / "cloud.ply").write_bytes(trimesh.exchange.ply.export_ply(trimesh.PointCloud(pts)))
    (tmp_path / "cloud.obj").write_text("".join(f"v {x} {y} {z}\n" for x, y, z in pts))
    for name in ("cloud.ply", "cloud.obj"):
        with pytest.raises(InputError, match="40 points and no faces: a point cloud"):
            load_mesh(tmp_path / name)


def test_vertices_without_z_are_refused_not_a_traceback(tmp_path):
    """An OBJ of a flat sheet written with 'v x y' lines used to crash the repair (AxisError)."""
    path = tmp_path / "sheet2d.obj"
    path.write_text("v 0 0\nv 500 0\nv 500 300\nv 0 300\nf 1 2 3\nf 1 3 4\n")
    with pytest.raises(InputError, match=r"2 coordinate\(s\) each.*x y z"):
        load_mesh(path, units="auto")
