"""Deposition against geometry worked out by hand: profile, tilt, back faces, shadows, linearity."""

from __future__ import annotations

import math

import numpy as np
import pytest

from paintnet.program import Program
from paintnet.sim import SprayParams, prepare_surface, simulate_thickness
from paintnet.sim.deposition import emitted_rate_um_mm2_s, planar_rate_um_s

from .geometry import join, plate, single_pose

H = 120.0
BIG = 1e6  # no subdivision: the plates' own grids are the evaluation vertices


def _film(mesh, program, **kw):
    params = SprayParams(max_edge_mm=BIG, eval_cell_mm=0.0, **kw)  # the grids, however fine
    return simulate_thickness(prepare_surface(mesh, params), program, params), params


@pytest.mark.parametrize("profile", ["beta", "gaussian"])
def test_perpendicular_pose_gives_the_radial_profile(profile):
    v, f = plate(150, 5)
    film, params = _film((v, f), single_pose([0, 0, 0], [0, 0, -1]), profile=profile, dwell_s=0.2)
    r = np.linalg.norm(v[:, :2], axis=1)
    # on a perpendicular plate at standoff (h/d)² cos γ / cos³ β = 1: the film is f_p(r)·t
    expect = 0.2 * planar_rate_um_s(r, params)
    np.testing.assert_allclose(film, expect, rtol=1e-9, atol=1e-12)
    assert np.all(film[r > params.footprint_radius_mm] == 0)
    assert film[r < 90].min() > 0
    assert film.max() == pytest.approx(0.2 * params.peak_rate_um_s)
    # symmetric under x -> -x, y -> -y and x <-> y (the grid maps onto itself)
    grid = film.reshape(61, 61)
    np.testing.assert_allclose(grid, grid[::-1, :], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(grid, grid[:, ::-1], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(grid, grid.T, rtol=1e-9, atol=1e-12)


def test_beta_exponent_changes_the_profile_shape():
    params = SprayParams(beta=3.0)
    r = np.array([0.0, 50.0, 100.0, 120.0])
    np.testing.assert_allclose(planar_rate_um_s(r, params) / 60.0, [1.0, 0.75**2, 0.0, 0.0])
    assert emitted_rate_um_mm2_s(params) == pytest.approx(60.0 * math.pi * 100.0**2 / 3.0)


def _tilted_expectation(q, theta, params, t_s):
    """The §2.2 formula written with angles (arccos / tan), independent of the simulator."""
    d = np.array([math.sin(theta), 0.0, -math.cos(theta)])
    g = -H * d
    n = np.array([0.0, 0.0, 1.0])
    v = q - g
    dist = np.linalg.norm(v, axis=1)
    beta = np.arccos(np.clip(v @ d / dist, -1, 1))
    gamma = np.arccos(np.clip(-(v @ n) / dist, -1, 1))
    r = H * np.tan(beta)
    R = params.footprint_radius_mm
    inside = (beta < math.pi / 2) & (gamma < math.pi / 2) & (r <= R)
    fp = np.where(inside, params.peak_rate_um_s * (1 - (r / R) ** 2), 0.0)
    return t_s * fp * (H / dist) ** 2 * np.cos(gamma) / np.cos(beta) ** 3


def test_tilted_gun_moves_and_stretches_the_footprint():
    theta = math.radians(30)
    d = [math.sin(theta), 0, -math.cos(theta)]
    v, f = plate(300, 2, half_y_mm=40)
    film, params = _film((v, f), single_pose([0, 0, 0], d), dwell_s=0.1, reach_mm=1000)
    np.testing.assert_allclose(
        film, _tilted_expectation(v, theta, params, 0.1), rtol=1e-7, atol=1e-9
    )
    # the footprint's extent along x on the plate, from the cone's edge rays
    alpha = params.half_angle_rad
    x_lo = -H * math.sin(theta) + H * math.cos(theta) * math.tan(theta - alpha)
    x_hi = -H * math.sin(theta) + H * math.cos(theta) * math.tan(theta + alpha)
    on_axis = np.abs(v[:, 1]) < 1e-9
    x, t = v[on_axis, 0], film[on_axis]
    assert np.all(t[(x > x_lo + 2) & (x < x_hi - 2)] > 0)
    assert np.all(t[(x < x_lo - 2) | (x > x_hi + 2)] == 0)
    assert x_hi - x_lo > 2 * params.footprint_radius_mm  # stretched beyond the perpendicular disc
    # the far side gets less paint per area than the near side at the same distance from p
    near, far = film[on_axis & np.isclose(v[:, 0], -60)], film[on_axis & np.isclose(v[:, 0], 60)]
    assert near[0] > far[0] > 0


def test_back_faces_get_nothing():
    v, f = plate(150, 10, up=False)
    film, _ = _film((v, f), single_pose([0, 0, 0], [0, 0, -1]), dwell_s=1.0)
    assert np.all(film == 0)


def test_plate_between_gun_and_part_casts_a_shadow():
    a = plate(200, 4)
    b = plate(70, 4, z_mm=60.0, x0=-80.0)  # covers x in [-150, -10], |y| <= 70 at z = 60
    prog = single_pose([0, 0, 0], [0, 0, -1])
    both, _ = _film(join(a, b), prog, dwell_s=0.1)
    alone, _ = _film(a, prog, dwell_s=0.1)
    na = len(a[0])
    fa, fb = both[:na], both[na:]
    x, y = a[0][:, 0], a[0][:, 1]
    # the segment nozzle (0,0,120) -> (x,y,0) crosses z = 60 at (x/2, y/2)
    # (points within 2 mm of the shadow's edge are left out: their rays graze b's rim)
    shadow = (x / 2 > -150 + 2) & (x / 2 < -10 - 2) & (np.abs(y / 2) < 70 - 2)
    clear = (x / 2 > -10 + 2) | (x / 2 < -150 - 2) | (np.abs(y / 2) > 70 + 2)
    assert alone[shadow].max() > 1.0  # there was paint to block
    assert np.all(fa[shadow] == 0)
    np.testing.assert_array_equal(fa[clear], alone[clear])
    assert fb.max() > 0  # the blocking plate is painted itself


def test_closed_box_underside_gets_nothing():
    import trimesh

    box = trimesh.creation.box(extents=(300, 300, 100))
    prog = single_pose([0, 0, 50], [0, 0, -1])
    params = SprayParams(max_edge_mm=20)
    surf = prepare_surface(box, params)
    film = simulate_thickness(surf, prog, params)
    assert np.all(film[surf.vertices[:, 2] < -49.9] == 0)
    assert film[surf.vertices[:, 2] > 49.9].max() > 0


def test_film_is_linear_in_dwell_time_and_additive_over_strokes():
    v, f = plate(300, 10)
    params = SprayParams(max_edge_mm=BIG, dwell_s=0.1)
    surf = prepare_surface((v, f), params)
    p1 = single_pose([0, 0, 0], [0.2, 0, -1])
    f1 = simulate_thickness(surf, p1, params)
    f3 = simulate_thickness(surf, p1, SprayParams(max_edge_mm=BIG, dwell_s=0.3))
    np.testing.assert_allclose(f3, 3 * f1, rtol=1e-12)
    s1 = np.array([[-200, -50, 0, 0, 0, -1], [150, -40, 0, 0, 0.1, -1]], float)
    s2 = np.array(
        [[100, 80, 0, 0, 0, -1], [-100, 60, 0, 0.2, 0, -1], [-150, 0, 0, 0, 0, -1]], float
    )
    both = simulate_thickness(surf, Program.from_strokes([s1, s2]), params)
    sep = simulate_thickness(surf, Program.from_strokes([s1]), params) + simulate_thickness(
        surf, Program.from_strokes([s2]), params
    )
    np.testing.assert_allclose(both, sep, rtol=1e-12, atol=1e-12)
    assert np.all(simulate_thickness(surf, Program.empty(), params) == 0)


def test_two_sided_mode_ignores_the_winding_but_not_occlusion():
    prog = single_pose([0, 0, 0], [0, 0, -1])
    up, _ = _film(plate(150, 10), prog, dwell_s=0.1)
    down, _ = _film(plate(150, 10, up=False), prog, dwell_s=0.1, two_sided=True)
    np.testing.assert_allclose(down, up, rtol=1e-12)
    a, b = plate(150, 10), plate(150, 10, z_mm=-30.0)  # b lies fully behind a
    both, _ = _film(join(a, b), prog, dwell_s=0.1, two_sided=True)
    assert np.all(both[len(a[0]) :] == 0) and both[: len(a[0])].max() > 0
