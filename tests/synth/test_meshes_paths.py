"""Mesh builders and stroke timing of the synthetic generator, against obvious slow versions."""

from __future__ import annotations

import numpy as np

from paintnet.synth.meshes import grid_solid, loft_rings, refine_lines
from paintnet.synth.paths import Waypoints, corner_loop, execute, pass_offsets, raster_rect


def test_grid_solid_volume_area_and_topology_match_the_cells():
    rng = np.random.default_rng(0)
    xs = np.cumsum(rng.uniform(20, 200, 6))
    ys = np.array([0.0, 50.0, 120.0])
    zs = np.cumsum(rng.uniform(20, 200, 5))
    occ = np.ones((5, 2, 4), bool)
    occ[1, :, 1] = False  # a through-hole
    occ[3, 0, 2] = False  # a pocket open to the front
    mesh = grid_solid(xs, ys, zs, occ, max_cell_mm=60.0)
    assert mesh.is_watertight and mesh.is_winding_consistent
    dx, dy, dz = np.diff(xs), np.diff(ys), np.diff(zs)
    cell_vol = dx[:, None, None] * dy[None, :, None] * dz[None, None, :]
    assert np.isclose(mesh.volume, cell_vol[occ].sum())
    # Slow obvious area: every face of a filled cell that borders an empty cell or the outside.
    area = 0.0
    pad = np.pad(occ, 1)
    for i, j, k in np.argwhere(occ):
        for axis, (a, b) in enumerate(((dy[j], dz[k]), (dx[i], dz[k]), (dx[i], dy[j]))):
            for step in (-1, 1):
                nb = [i + 1, j + 1, k + 1]
                nb[axis] += step
                if not pad[tuple(nb)]:
                    area += a * b
    assert np.isclose(mesh.area, area)
    assert mesh.euler_number == 0  # one through-hole: genus 1
    assert np.linalg.norm(mesh.edges_unique_length.max()) <= 60.0 * np.sqrt(2) + 1e-9


def test_refine_lines_keeps_the_lines_and_bounds_the_cells():
    lines = np.array([0.0, 10.0, 250.0, 260.0])
    fine, parent = refine_lines(lines, 100.0)
    assert set(lines) <= set(fine)
    assert np.diff(fine).max() <= 100.0 + 1e-9
    assert np.array_equal(np.unique(parent), [0, 1, 2])


def test_loft_rings_is_closed_and_outward():
    th = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    rings = np.stack(
        [
            np.stack([r * np.cos(th), r * np.sin(th), np.full(24, z)], 1)
            for r, z in [(50, 10), (60, 90)]
        ]
    )
    mesh = loft_rings(rings, np.zeros(3), np.array([0.0, 0.0, 100.0]))
    assert mesh.is_watertight and mesh.volume > 0


def test_execute_samples_at_constant_speed_along_the_path():
    pts = np.array([[0.0, 0, 0], [1000.0, 0, 0], [1000.0, 300.0, 0]])
    poses = execute(pts, np.array([[0.0, 0, -1]] * 3), speed_mm_s=400.0, dt_s=0.004)
    steps = np.linalg.norm(np.diff(poses[:, :3], axis=0), axis=1)
    corner = np.argmax(poses[:, 1] > 0)  # the one step that cuts the corner is shorter
    keep = np.ones(len(steps), bool)
    keep[corner - 1] = False
    assert np.allclose(steps[keep], 1.6)
    assert len(poses) == int(1300 / 1.6) + 1
    assert np.allclose(np.linalg.norm(poses[:, 3:], axis=1), 1.0)


def test_execute_times_a_gun_swing_by_the_nozzle_arc():
    p = np.zeros((2, 3))
    d = np.array([[0.0, 0, 1], [1.0, 0, 0]])
    poses = execute(p, d, speed_mm_s=400.0, dt_s=0.004, standoff_mm=120.0)
    chord = 120.0 * np.sqrt(2)  # the nozzle moves along the chord between its two positions
    assert len(poses) == int(chord / 1.6) + 1
    assert np.allclose(poses[:, :3], 0.0)


def test_pass_offsets_spacing_and_edges():
    for width in (30.0, 80.0, 101.0, 333.0, 1234.5):
        off = pass_offsets(width, 100.0)
        assert off.min() >= 0 and off.max() <= width
        if len(off) == 1:
            assert np.isclose(off[0], width / 2) and width <= 80.0
        else:
            assert np.isclose(off[0], 30.0) and np.isclose(off[-1], width - 30.0)
            assert np.diff(off).max() <= 100.0 + 1e-9


def test_raster_rect_stays_on_the_rectangle():
    o, u, v = np.array([5.0, 0, 0]), np.array([0.0, 1, 0]), np.array([0.0, 0, 1])
    pts = raster_rect(o, u, v, 700.0, 450.0, 100.0, margin_u_mm=10.0)
    assert np.allclose(pts[:, 0], 5.0)
    assert pts[:, 1].min() >= 10.0 - 1e-9 and pts[:, 1].max() <= 690.0 + 1e-9
    assert len(pts) == 2 * len(pass_offsets(450.0, 100.0))


def test_corner_loop_closes_with_overlap():
    c = [np.array(p, float) for p in ([0, 0, 0], [500, 0, 0], [500, 0, 400], [0, 0, 400])]
    d = [np.array([0.0, 1, 0])] * 4
    wp = corner_loop(c, d, d, overlap_mm=100.0)
    pts, dirs = wp.arrays()
    assert np.allclose(pts[-1], [100.0, 0, 0])
    assert isinstance(wp, Waypoints) and np.allclose(dirs, [0, 1, 0])
