"""The paintable surface (gun fits at standoff along the outward normal) and its report keys."""

import numpy as np
import trimesh

from paintnet.sim import SprayParams, paintable_mask, prepare_surface, simulate_part
from paintnet.synth.coverage import paintable_mask as synth_paintable_mask


def _slot() -> trimesh.Trimesh:
    """Two 400 x 400 x 20 mm plates 60 mm apart: their facing sides are not paintable."""
    a = trimesh.creation.box((400.0, 400.0, 20.0))
    b = a.copy()
    a.apply_translation((0, 0, -40.0))
    b.apply_translation((0, 0, 40.0))
    return trimesh.util.concatenate([a, b])


def test_paintable_box_is_all_and_slot_is_not():
    params = SprayParams()
    box = prepare_surface(trimesh.creation.box((500.0, 300.0, 200.0)), params)
    assert paintable_mask(box, params.standoff_mm).all()
    s = prepare_surface(_slot(), params)
    ok = paintable_mask(s, params.standoff_mm)
    facing = (np.abs(s.vertices[:, 2]) < 31.0) & (np.abs(s.normals[:, 2]) > 0.99)
    inner = facing & (np.abs(s.vertices[:, :2]).max(axis=1) < 150.0)
    assert inner.any() and not ok[inner].any()
    assert ok[np.abs(s.vertices[:, 2]) > 49.0].all()  # the outer sides
    assert synth_paintable_mask is paintable_mask  # synth uses the simulator's notion


def test_simulate_reports_paintable_figures():
    mesh = trimesh.creation.box((300.0, 300.0, 100.0))
    x = np.linspace(-200, 200, 41)
    poses = np.stack([x, np.zeros_like(x), np.full_like(x, 50.0)], 1)
    from paintnet.program import Program

    prog = Program.from_strokes([np.concatenate([poses, np.tile([0, 0, -1.0], (41, 1))], 1)])
    m = simulate_part(mesh, prog).metrics
    assert m["paintable_area_percent"] == 100.0
    assert 0 < m["paintable_above_target_percent"] < 100
    assert m["paintable_above_target_percent"] == m["area_above_target_percent"]


def test_paintable_film_cv_is_taken_on_the_paintable_vertices_bare_ones_included():
    """film_cv counts each program's painted vertices; paintable_film_cv the same set for all."""
    from paintnet.sim import paintable_metrics
    from paintnet.sim.coverage import film_cv

    a = np.array([1.0, 1.0, 2.0, 1.0])
    paintable = np.array([True, True, True, False])
    film = np.array([10.0, 20.0, 0.0, 50.0])  # a bare paintable vertex, a painted unpaintable one
    m = paintable_metrics(film, a, paintable, 15.0)
    mean = 30.0 / 4.0
    want = np.sqrt(((10 - mean) ** 2 + (20 - mean) ** 2 + 2 * mean**2) / 4.0) / mean
    assert np.isclose(m["paintable_film_cv"], want)
    assert not np.isclose(m["paintable_film_cv"], film_cv(film, a))
    even = paintable_metrics(np.array([15.0, 15.0, 15.0, 90.0]), a, paintable, 15.0)
    assert even["paintable_film_cv"] == 0.0  # the unpaintable vertex does not count
