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
