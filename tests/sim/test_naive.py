"""The fast simulator equals the slow all-pairs one (independent float64 occlusion test)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from paintnet.program import Program
from paintnet.sim import SprayParams, gun_samples, prepare_surface, simulate_thickness
from paintnet.sim.naive import naive_film_um

from .geometry import join, plate


def _scene(seed: int):
    rng = np.random.default_rng(seed)
    sphere = trimesh.creation.icosphere(subdivisions=1, radius=rng.uniform(40, 80))
    sphere.apply_translation(rng.uniform(-60, 60, 3) + [0, 0, 80])
    box = trimesh.creation.box(extents=rng.uniform(40, 120, 3))
    box.apply_translation(rng.uniform(-100, 100, 3) + [0, 0, 40])
    base = plate(200, 40)
    return join(base, (sphere.vertices, sphere.faces), (box.vertices, box.faces)), rng


def _program(rng, n_strokes: int) -> Program:
    strokes = []
    for _ in range(n_strokes):
        n = int(rng.integers(1, 5))
        p = rng.uniform(-150, 150, (n, 3)) * [1, 1, 0.5] + [0, 0, 60]
        d = rng.normal(size=(n, 3)) * 0.4 + [0, 0, -1]
        strokes.append(np.column_stack([np.cumsum(p, axis=0) / np.arange(1, n + 1)[:, None], d]))
    return Program.from_strokes(strokes)


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize(
    ("profile", "two_sided"), [("beta", False), ("gaussian", False), ("beta", True)]
)
def test_fast_equals_naive_on_random_scenes(seed, profile, two_sided):
    (v, f), rng = _scene(seed)
    params = SprayParams(
        profile=profile, beta=float(rng.uniform(1.5, 4)), max_edge_mm=45.0, step_mm=25.0
    )
    surf = prepare_surface((v, f), params)
    prog = _program(rng, 4)
    fast = simulate_thickness(surf, prog, params)
    slow = naive_film_um(surf, gun_samples(prog, params), params, "numpy", original_faces=(v, f))
    assert slow.max() > 0 and (slow == 0).any()
    bare = SprayParams(**{**params.to_dict(), "occlusion": False})
    assert (simulate_thickness(surf, prog, bare) > slow + 1e-6).sum() > 10  # shadows exist
    np.testing.assert_allclose(fast, slow, rtol=1e-9, atol=1e-9 * slow.max())
