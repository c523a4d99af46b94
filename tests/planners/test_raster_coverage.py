"""The raster baseline through the open simulator: it reaches every face of a box, not the
inside of a shelf, and six sides beat noether's single mesh normal on a closed part."""

from __future__ import annotations

import trimesh

from paintnet import sim
from paintnet.planners import RasterConfig, plan_raster
from tests.planners.parts import open_shelf


def _metrics(mesh, cfg=None):
    return sim.evaluate_coverage(mesh, plan_raster(mesh, cfg))


def test_raster_coverage_box_vs_shelf_vs_single_sided():
    box = trimesh.creation.box((600.0, 400.0, 300.0))
    on_box = _metrics(box)
    assert on_box["painted_area_percent"] > 99.9  # every face gets paint
    single = _metrics(box, RasterConfig(sides="pca2"))
    # noether-like (±smallest axis only): the four other faces get only grazing overspray
    assert single["area_above_target_percent"] < 0.6 * on_box["area_above_target_percent"]
    on_shelf = _metrics(open_shelf())
    # compartment ceilings, floors and side walls are hidden from all six sides
    assert on_shelf["painted_area_percent"] < on_box["painted_area_percent"] - 10.0
    assert on_shelf["area_above_target_percent"] < on_box["area_above_target_percent"] - 20.0
