"""Thin and small features (issue 25, item 3): plates 1-10 mm thick, holes, pockets with 5 mm walls.

The parts come from ``benchmarks/thin_parts.py`` (coarse CAD boxes, subdivided by the simulator
to 20 mm edges), planned without a sketch with the raster on the same simulator.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from paintnet.plan.pipeline import PlanConfig, plan_part
from paintnet.sim import SprayParams

_spec = importlib.util.spec_from_file_location(
    "thin_parts", Path(__file__).resolve().parents[2] / "benchmarks" / "thin_parts.py"
)
assert _spec is not None and _spec.loader is not None
thin_parts = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(thin_parts)
plate, plate_round_holes = thin_parts.plate, thin_parts.plate_round_holes
plate_square_holes, pocket = thin_parts.plate_square_holes, thin_parts.pocket


def _plan(mesh):
    return plan_part(mesh, cfg=PlanConfig(use_sketch=False), params=SprayParams())


PARTS = {
    "plate_1mm": lambda: plate(300, 200, 1),
    "plate_3mm": lambda: plate(300, 200, 3),
    "plate_10mm": lambda: plate(300, 200, 10),
    "plate_3mm_square_holes": lambda: plate_square_holes(
        300, 200, 3, [(50, 110, 50, 110), (180, 240, 90, 150)]
    ),
    "plate_3mm_round_holes": lambda: plate_round_holes(
        300, 200, 3, [(80, 100, 30), (210, 100, 30)]
    ),
    "pocket_wall5": lambda: pocket(300, 200, 60, 5, 40),
    "pocket_wall10": lambda: pocket(300, 200, 60, 10, 40),
}


@pytest.mark.parametrize("name", sorted(PARTS))
def test_thin_part_is_at_target_and_more_level_than_the_raster(name):
    res = _plan(PARTS[name]())
    final, raster = res.metrics["final"], res.metrics["raster"]
    assert final["paintable_above_target_percent"] >= 99.0, name
    assert final["film_cv"] <= raster["film_cv"], (name, final["film_cv"], raster["film_cv"])
    assert final["paintable_film_cv"] <= raster["paintable_film_cv"], name


def test_a_pocket_smaller_than_the_footprint_is_more_level_than_the_raster():
    """100 x 70 x 25 mm, 5 mm walls, 15 mm deep: the LP's 3.6 s plan laid the floor at 1.5 x the
    mean film (film CV 0.303, raster 0.255); levelling's extra second (``level_min_extra_s``)
    evens it, and stays within that second."""
    res = _plan(pocket(100, 70, 25, 5, 15))
    final, raster = res.metrics["final"], res.metrics["raster"]
    assert final["paintable_above_target_percent"] >= 99.0
    assert final["film_cv"] <= raster["film_cv"]
    level = res.info["complete"]["level"]
    assert level["applied"] and level["film_cv_after"] < level["film_cv_before"]
    t = res.timing.spray_time_s(res.program)
    assert t * (1.0 - 1.0 / level["spray_time_ratio"]) <= 1.1  # 1 s, and the repair LP's bit


def test_uneven_lists_the_unpaintable_inner_walls_of_a_small_pocket():
    """A 100 x 70 x 25 mm block with a 15 mm deep pocket and 5 mm walls: the inner walls face
    each other 60 and 90 mm apart (under the 120 mm standoff), so no gun faces them; the plan's
    ``uneven`` regions are on those four walls, pointing into the pocket, with their film."""
    res = _plan(pocket(100, 70, 25, 5, 15))
    un = res.metrics["uneven"]
    regions = un["regions"]
    walls = [r for r in regions if abs(r["normal"][2]) < 0.1]
    assert walls == regions  # on this coarse surface each wall is two regions, split where the
    # middle column of the wall has only rim and floor-edge vertices (blended, paintable normals)
    assert {tuple(np.round(r["normal"]).astype(int)) for r in walls} == {
        (1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0)
    }  # fmt: skip
    inner_area = 2 * (90 + 60) * 15.0
    total = sum(r["area_mm2"] for r in regions)
    # a third of each wall face's area sits on its rim and floor-edge vertices, which are paintable
    assert 0.4 * inner_area <= total <= 1.1 * inner_area
    for r in regions:
        n, c = np.asarray(r["normal"]), np.asarray(r["centroid_mm"])
        assert n[:2] @ (np.array([50.0, 35.0]) - c[:2]) > 0  # facing into the pocket
        assert 10.0 <= c[2] <= 25.0
        assert 0 < r["film_min_um"] <= r["film_mean_um"] <= r["film_max_um"]
        assert r["reason"].startswith("not paintable")
    assert 0 < un["variance_share"] < 1 and un["area_percent"] >= 100 * total / res.surface.area_mm2


def test_uneven_is_empty_on_a_plate():
    assert _plan(plate(300, 200, 3)).metrics["uneven"]["regions"] == []
