"""The evaluation surface of a mesh finer than the footprint needs: clustered to one vertex per
``eval_cell_mm`` cell and facing, with the part's area, the two sides of a thin wall kept apart,
per-vertex outputs in the file's order, and the same film figures as on every vertex."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from paintnet.program import Program
from paintnet.sim import SprayParams, prepare_surface, simulate_part

from .geometry import line_stroke, plate


def _raster(half_mm: float, z_mm: float = 0.0) -> Program:
    ys = np.arange(-half_mm, half_mm + 1e-9, 70.0)
    return Program.from_strokes(
        [line_stroke(-half_mm - 100, half_mm + 100, y, 40, z=z_mm) for y in ys]
    )


def test_coarse_meshes_are_not_clustered():
    box = trimesh.creation.box(extents=(600, 400, 300))
    s = prepare_surface(box, SprayParams())
    assert s.cell_mm is None and s.num_original == len(box.vertices)
    np.testing.assert_array_equal(s.mesh_vertices, box.vertices)


def test_fine_plate_clustered_gives_the_film_of_every_vertex():
    v, f = plate(250, 2.5)  # 40 401 vertices, 6 mm² each
    prog = _raster(250)
    fine = simulate_part((v, f), prog, params=SprayParams(max_edge_mm=1e6, eval_cell_mm=0))
    params = SprayParams(max_edge_mm=1e6)
    coarse = simulate_part((v, f), prog, params=params)
    s = coarse.surface
    assert s.cell_mm == params.eval_cell_mm and s.num_original == 0
    assert s.num_vertices < len(v) / 10
    np.testing.assert_allclose(s.area_mm2, 500.0**2, rtol=1e-9)  # the area is kept exactly
    for key in ("mean_film_um", "area_above_target_percent", "overspray_percent"):
        np.testing.assert_allclose(coarse.metrics[key], fine.metrics[key], rtol=0.01, atol=0.2)
    np.testing.assert_allclose(coarse.metrics["film_cv"], fine.metrics["film_cv"], atol=0.01)
    # per-vertex outputs follow the file: each vertex gets its cell's film, close to its own
    at_v = coarse.film_at_mesh_vertices()
    assert at_v.shape == (len(v),)
    inner = np.abs(v[:, :2]).max(axis=1) < 200
    np.testing.assert_allclose(at_v[inner], fine.film_um[inner], rtol=0.05)
    assert s.describe()["resolution"].startswith("clustered")


def test_thin_wall_keeps_both_sides_apart():
    """A 2 mm plate (both faces, fine grids): each side's cells keep their own normal."""
    top_v, top_f = plate(200, 2.5, z_mm=1.0)
    bot_v, bot_f = plate(200, 2.5, z_mm=-1.0, up=False)
    v = np.vstack([top_v, bot_v])
    f = np.vstack([top_f, bot_f + len(top_v)])
    s = prepare_surface((v, f), SprayParams(max_edge_mm=1e6))
    assert s.cell_mm is not None
    up = s.normals[:, 2] > 0.99
    down = s.normals[:, 2] < -0.99
    assert (up | down).all() and up.sum() == down.sum()
    np.testing.assert_allclose(s.vertex_areas[up].sum(), 400.0**2, rtol=1e-9)
    # the top gets paint from above, the bottom none (back faces, occluded)
    res = simulate_part((v, f), _raster(200, z_mm=1.0), params=SprayParams(max_edge_mm=1e6))
    assert res.film_um[up].max() > 10 and res.film_um[down].max() == 0


@pytest.mark.parametrize("subdivisions", [6])
def test_fine_sphere_is_clustered_to_its_area(subdivisions):
    """An 82 k-face sphere of radius 200 mm: about one evaluation vertex per cell²."""
    ico = trimesh.creation.icosphere(subdivisions, radius=200.0)
    s = prepare_surface(ico, SprayParams())
    cell = SprayParams().eval_cell_mm
    assert s.num_vertices < 2.5 * ico.area / cell**2
    np.testing.assert_allclose(s.area_mm2, ico.area, rtol=1e-9)
    radial = np.einsum("ij,ij->i", s.normals, s.vertices / 200.0)
    assert radial.min() > 0.98  # cluster normals still point outward
    np.testing.assert_allclose(np.linalg.norm(s.vertices, axis=1), 200.0, rtol=1e-9)  # on it
