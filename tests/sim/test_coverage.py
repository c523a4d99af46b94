"""PC and the absolute film metrics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from paintnet.program import Program
from paintnet.sim import (
    SprayParams,
    evaluate_coverage,
    film_metrics,
    paint_coverage,
    prepare_surface,
    simulate_many,
    simulate_thickness,
)
from paintnet.sim.coverage import weighted_percentile

from .geometry import line_stroke, plate, single_pose


def _slow_pc(pred, ref, q=10.0):
    nz = [t for t in ref if not math.isclose(t, 0, abs_tol=1e-8)]
    thr = float(np.percentile(nz, q))
    covered = [i for i, t in enumerate(ref) if t > 1e-8 and t >= thr]
    return 100.0 * sum(pred[i] >= thr for i in covered) / len(covered)


def test_pc_matches_the_definition_on_random_films():
    rng = np.random.default_rng(3)
    for _ in range(20):
        ref = rng.gamma(2.0, 5.0, 300) * (rng.random(300) < 0.7)
        pred = ref * rng.uniform(0.3, 1.5, 300) * (rng.random(300) < 0.9)
        out = paint_coverage(pred, ref)
        assert out["pc_percent"] == pytest.approx(_slow_pc(pred, ref))
        faces = rng.integers(0, 300, (200, 3))
        face_pc = paint_coverage(pred, ref, faces=faces)["pc_face_percent"]
        assert face_pc == pytest.approx(_slow_pc(pred[faces].mean(1), ref[faces].mean(1)))
        # PC does not depend on the flux scale
        assert paint_coverage(3 * pred, 3 * ref)["pc_percent"] == pytest.approx(out["pc_percent"])


def test_weighted_percentile_with_equal_weights_is_the_inverted_cdf():
    rng = np.random.default_rng(0)
    x = rng.random(101)
    for q in (0, 10, 50, 90):
        got = weighted_percentile(x, np.ones_like(x), q)
        assert got == pytest.approx(np.percentile(x, q, method="inverted_cdf"))


@pytest.fixture(scope="module")
def part():
    params = SprayParams(max_edge_mm=1e6)
    surf = prepare_surface(plate(400, 10), params)
    s1 = line_stroke(-350, 350, -60, 8)
    s2 = line_stroke(350, -350, 60, 8)
    return surf, params, s1, s2


def test_pc_of_a_program_against_itself_is_100_and_of_nothing_is_0(part):
    surf, params, s1, s2 = part
    expert = Program.from_strokes([s1, s2])
    m = evaluate_coverage(surf, expert, expert, params)
    assert m["pc_percent"] == 100.0 and m["pc_area_percent"] == 100.0
    assert m["pc_face_percent"] == 100.0
    e = evaluate_coverage(surf, Program.empty(), expert, params)
    assert e["pc_percent"] == 0.0 and e["pc_area_percent"] == 0.0
    assert math.isnan(e["mean_film_um"]) and e["painted_area_percent"] == 0.0


def test_coverage_of_a_union_is_at_least_each_parts(part):
    surf, params, s1, s2 = part
    expert = Program.from_strokes([s1, s2])
    ref = simulate_thickness(surf, expert, params)
    a = simulate_thickness(surf, Program.from_strokes([s1[::-1] + [0, 30, 0, 0, 0, 0]]), params)
    b = simulate_thickness(surf, Program.from_strokes([s2 + [0, 40, 0, 0, 0, 0]]), params)
    pa, pb, pab = (paint_coverage(x, ref, surf.vertex_areas) for x in (a, b, a + b))
    for key in ("pc_percent", "pc_area_percent"):
        assert pab[key] >= max(pa[key], pb[key])
        assert 0 < pa[key] < 100
    # the union program simulated as one equals the sum of its parts
    both = Program.from_strokes([s1[::-1] + [0, 30, 0, 0, 0, 0], s2 + [0, 40, 0, 0, 0, 0]])
    np.testing.assert_allclose(simulate_thickness(surf, both, params), a + b, rtol=1e-12)


def test_absolute_metrics_on_a_known_film():
    areas = np.array([1.0, 1.0, 2.0, 4.0])
    film = np.array([0.0, 10.0, 10.0, 10.0])
    m = film_metrics(film, areas, emitted_um_mm2=140.0, target_film_um=10.0)
    assert m["mean_film_um"] == pytest.approx(10.0)
    assert m["film_cv"] == pytest.approx(0.0)
    assert m["painted_area_percent"] == pytest.approx(87.5)
    assert m["area_above_target_percent"] == pytest.approx(87.5)
    assert m["mean_film_all_um"] == pytest.approx(70 / 8)
    assert m["overspray_percent"] == pytest.approx(50.0)  # 70 of 140 landed
    m2 = film_metrics(np.array([5.0, 15.0]), np.ones(2), 20.0, 10.0)
    assert m2["film_cv"] == pytest.approx(0.5)


def test_overspray_is_near_zero_on_a_wide_plate_and_total_off_the_part():
    params = SprayParams(max_edge_mm=1e6, dwell_s=0.1)
    surf = prepare_surface(plate(300, 5), params)
    on = evaluate_coverage(surf, single_pose([0, 0, 0], [0, 0, -1]), None, params)
    assert on["overspray_percent"] < 1.0  # flux conservation, up to the surface quadrature
    tilted = evaluate_coverage(surf, single_pose([0, 0, 0], [0.5, 0, -1]), None, params)
    assert tilted["overspray_percent"] < 1.5
    half = evaluate_coverage(surf, single_pose([300, 0, 0], [0, 0, -1]), None, params)
    assert 45 < half["overspray_percent"] < 55  # half the footprint is off the edge
    off = evaluate_coverage(surf, single_pose([2000, 0, 0], [0, 0, -1]), None, params)
    assert off["overspray_percent"] == 100.0
    assert on["pc_percent"] is None


def test_simulate_many_equals_one_by_one(part):
    surf, params, s1, s2 = part
    items = [
        (surf, Program.from_strokes([s1]), Program.from_strokes([s1, s2])),
        (surf, Program.from_strokes([s2])),
    ]
    many = simulate_many(items, params)
    assert many[0] == evaluate_coverage(*items[0], params)
    assert many[1]["mean_film_um"] == evaluate_coverage(*items[1], None, params)["mean_film_um"]
