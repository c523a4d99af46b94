"""Scan-like meshes built here (no downloads): a noisy blob with holes punched, patches wound
the wrong way, a fin on a non-manifold edge, loose fragments and single triangles, a second
closed body wound inside out, 100 k+ faces, and the same mesh as a triangle-soup STL. Loading
must repair them as docs/MESHES.md says: one warning, vertices kept in file order, every body
consistently wound, closed bodies outward, the open blob wound as most of it was."""

from __future__ import annotations

import logging

import numpy as np
import pytest
import trimesh

from paintnet.errors import InputError
from paintnet.io.mesh import load_mesh, repair_mesh
from tests.helpers.mesh_corpus import damaged_scan as _scan


def _winding_consistent(faces: np.ndarray) -> bool:
    """No edge shared by exactly two faces is run the same way by both."""
    e = faces[:, [[0, 1], [1, 2], [2, 0]]].reshape(-1, 2)
    key = np.sort(e, axis=1)
    _, inv, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    inv = inv.ravel()
    two = counts[inv] == 2
    directed = e[two]
    return len(np.unique(directed, axis=0)) == len(directed)


def _check_repaired(mesh: trimesh.Trimesh, info: dict, blob: trimesh.Trimesh) -> None:
    f = np.asarray(mesh.faces)
    nb = info["blob_faces"]
    assert _winding_consistent(f)
    # the open blob keeps the winding most of it had: outward, as the undamaged scan
    centres = np.asarray(mesh.vertices)[f[:nb]].mean(axis=1)
    normals = np.asarray(trimesh.Trimesh(mesh.vertices, f[:nb], process=False).face_normals)
    assert (np.einsum("ij,ij->i", normals, centres) > 0).mean() > 0.99
    # the closed second body was turned outward
    body = trimesh.Trimesh(mesh.vertices, f[-info["body_faces"] :], process=False)
    assert body.is_watertight and body.volume > 0


@pytest.mark.parametrize("seed", range(3))
def test_scan_repair_winds_every_body_consistently(seed):
    mesh, info = _scan(seed=seed)
    n_vertices = len(mesh.vertices)
    v_before = np.asarray(mesh.vertices).copy()
    check = repair_mesh(mesh)
    assert check.non_manifold_edges == 1
    assert check.inconsistent_edges > 0 and check.flipped_faces >= info["flipped"]
    assert check.bodies >= 5  # blob, fin, two lone triangles, the strip, the second body
    assert check.two_sided
    np.testing.assert_array_equal(mesh.vertices, v_before)  # never moved, merged, reordered
    assert len(mesh.vertices) == n_vertices
    _check_repaired(mesh, info, mesh)
    again = repair_mesh(mesh)  # idempotent: the winding is already consistent
    assert again.inconsistent_edges == 0 and again.flipped_faces == 0


def test_scan_loads_from_ply_with_one_warning_and_strict_refuses(tmp_path, caplog):
    mesh, info = _scan()
    path = tmp_path / "scan.ply"
    mesh.export(path)
    with caplog.at_level(logging.WARNING, logger="paintnet"):
        loaded = load_mesh(path)
    lines = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert len(lines) == 1
    assert "1 edge(s) shared by more than two faces" in lines[0]
    assert "opposite winding" in lines[0] and "re-wound" in lines[0]
    assert loaded.metadata["paintnet"]["mesh_check"].two_sided
    _check_repaired(loaded, info, loaded)
    with pytest.raises(InputError, match="strict-mesh"):
        load_mesh(path, strict=True)


def test_triangle_soup_stl_is_merged_and_repaired(tmp_path):
    """STL stores every corner apart; merged, it repairs like the indexed PLY."""
    mesh, info = _scan(seed=1)
    stl = tmp_path / "scan.stl"
    mesh.export(stl)
    loaded = load_mesh(stl)
    meta = loaded.metadata["paintnet"]
    assert meta["file_vertices"] == 3 * len(mesh.faces)
    check = meta["mesh_check"]
    assert check.bodies < 20  # not one body per triangle
    ply = repair_mesh(mesh)
    assert (check.non_manifold_edges, check.inconsistent_edges) == (
        ply.non_manifold_edges,
        ply.inconsistent_edges,
    )
    # same surface: the same vertices (STL holds float32) and the same faces
    assert len(loaded.faces) == len(mesh.faces)
    np.testing.assert_allclose(loaded.area, mesh.area, rtol=1e-5)
    assert _winding_consistent(np.asarray(loaded.faces))


def test_large_scan_repairs_in_seconds(tmp_path):
    """327 k faces, two flipped patches, a hole and lone triangles: the repair is vectorised
    (one tree for all bodies), so it takes seconds, not one pass per body."""
    import time

    mesh, info = _scan(subdivisions=7, seed=2)
    assert len(mesh.faces) > 100_000
    t0 = time.perf_counter()
    check = repair_mesh(mesh)
    elapsed = time.perf_counter() - t0
    assert check.flipped_faces >= info["flipped"]
    _check_repaired(mesh, info, mesh)
    assert elapsed < 20.0  # generous: a shared 2-core machine; ~1 s when idle


def test_many_lone_fragments():
    """A scan's noise: thousands of one-face bodies plus one wrongly wound face among them."""
    rng = np.random.default_rng(0)
    n = 3000
    base = rng.uniform(0, 500, (n, 1, 3))
    tri = base + np.array([[0, 0, 0], [3.0, 0, 0], [0, 3.0, 0]])
    quad_v = np.array([[0, 0, 600.0], [10, 0, 600], [0, 10, 600], [10, 10, 600]])
    v = np.vstack([tri.reshape(-1, 3), quad_v])
    f = np.vstack([np.arange(3 * n).reshape(-1, 3), [[3 * n, 3 * n + 1, 3 * n + 2]],
                   [[3 * n + 1, 3 * n + 2, 3 * n + 3]]])  # fmt: skip
    mesh = trimesh.Trimesh(v, f, process=False)
    check = repair_mesh(mesh)
    assert check.bodies == n + 1 and check.inconsistent_edges == 1 and check.flipped_faces == 1
    assert _winding_consistent(np.asarray(mesh.faces))
