"""Template initialisation of the output layer (paintnet.train.template)."""

import numpy as np
import torch

from paintnet.model.build import ModelConfig, build_model
from paintnet.train.template import (
    apply_head_init,
    init_head_from_template,
    medoid_index,
    template_segments,
)


def _poses(rng, n, offset):
    p = rng.normal(size=(n, 6)) * 0.1
    p[:, 0] += offset
    return p


def test_medoid_is_the_program_closest_to_the_others(rng):
    sets = [_poses(rng, 40, off) for off in (0.0, 0.1, 0.2, 0.3, 3.0)]
    assert medoid_index(sets) == 2  # the median program, not pulled towards the outlier
    assert medoid_index(sets[:1]) == 0


def test_template_fills_or_thins_to_k(rng):
    items = [{"poses": _poses(rng, 30, 0.0), "segments": rng.normal(size=(7, 4, 6)), "name": "a"}]
    segs, name = template_segments(items, 10)
    assert segs.shape == (10, 4, 6) and name == "a"
    # every original segment is kept when K* exceeds the program's count
    for s in items[0]["segments"]:
        assert np.any(np.all(np.isclose(segs, s), axis=(1, 2)))
    thin, _ = template_segments(items, 3)
    assert thin.shape == (3, 4, 6)


def test_initialised_head_outputs_the_template_for_a_zero_feature(rng):
    k, lam, w = 5, 4, 0.25
    segs = rng.normal(size=(k, lam, 6))
    d = rng.normal(size=(k, lam, 3))
    segs[..., 3:] = w * d / np.linalg.norm(d, axis=-1, keepdims=True)
    layer = torch.nn.Linear(8, k * lam * 6).double()
    init_head_from_template(layer, segs, w)
    with torch.no_grad():
        raw = layer(torch.zeros(1, 8, dtype=torch.float64)).view(k, lam, 6).numpy()
    np.testing.assert_allclose(raw[..., :3], segs[..., :3], atol=1e-12)
    dirs = np.tanh(raw[..., 3:])
    dirs = w * dirs / np.linalg.norm(dirs, axis=-1, keepdims=True)
    np.testing.assert_allclose(dirs, segs[..., 3:], atol=1e-9)


def test_model_starts_near_the_template(rng):
    cfg = ModelConfig.for_segments(120, 4, 1).with_encoder("tiny")
    cfg = ModelConfig.from_dict({**cfg.to_dict(), "hidden": [32, 32], "dropout": 0.0})
    model = build_model(cfg, seed=0)
    k = cfg.output_shape[0]
    items = []
    for off in (0.0, 0.05, 0.1):
        segs = rng.normal(size=(k, 4, 6)) * 0.05
        segs[..., 0] += off
        segs[..., 3:] = 0.25 * np.array([0.0, 0.0, -1.0])
        items.append({"poses": segs.reshape(-1, 6), "segments": segs, "name": str(off)})
    before = model.head.out.weight.detach().abs().mean().item()
    assert apply_head_init(model, items, seed=0) == "0.05"
    assert model.head.out.weight.detach().abs().mean().item() < 0.2 * before
    model.eval()
    with torch.no_grad():
        out = model(torch.from_numpy(rng.uniform(-1, 1, (2, 256, 3)).astype(np.float32))).numpy()
    # positions within the shrunk input-dependent part of the medoid's, directions downwards
    assert np.abs(out[..., :3] - items[1]["segments"][None, ..., :3]).mean() < 0.3
    assert (out[..., 5] < -0.2).mean() > 0.9
