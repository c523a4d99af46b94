"""Planner: output shapes, direction norms, determinism, cached groups, config round trips."""

import json

import numpy as np
import pytest
import torch

from paintnet.data.segments import k_star
from paintnet.errors import InputError
from paintnet.model.build import ModelConfig, SAGroups, build_model, compute_groups
from paintnet.model.config import EncoderConfig


def _cloud(b=2, n=256, seed=0):
    g = torch.Generator().manual_seed(seed)
    return torch.rand(b, n, 3, generator=g) * 2 - 1


def _tiny(**kw):
    return ModelConfig(hidden=(64, 64), **kw).with_encoder("tiny")


@pytest.mark.parametrize("lam", [1, 4, 10])
def test_output_shape_follows_k_star(lam):
    cfg = _tiny(num_segments=k_star(500, lam, 1 if lam > 1 else 0), lambda_points=lam)
    out = build_model(cfg, seed=0)(_cloud())
    assert out.shape == (2, cfg.num_segments, lam, 6) and out.dtype == torch.float32
    assert ModelConfig.for_segments(2000, 4, 1).num_segments == 666
    assert ModelConfig.for_segments(500, 10, 1).num_segments == k_star(500, 10, 1)


def test_multipath_shape():
    cfg = _tiny(kind="multipath", num_strokes=6, stroke_points=20)
    assert build_model(cfg)(_cloud()).shape == (2, 6, 20, 6)


def test_directions_are_unit_times_weight_and_positions_unbounded():
    cfg = _tiny(num_segments=30, weight_orient=0.25)
    model = build_model(cfg, seed=1)
    with torch.no_grad():
        model.head.out.bias[::6] += 5.0  # push x positions far outside tanh range
        out = model(_cloud())
    torch.testing.assert_close(out[..., 3:].norm(dim=-1), torch.full(out.shape[:3], 0.25))
    assert out[..., 0].abs().max() > 2.0


def test_zero_direction_is_guarded():
    from paintnet.model.heads import normalize_directions

    v = torch.zeros(2, 3, requires_grad=True)
    out = normalize_directions(v, 0.25, 1e-6)
    out.sum().backward()
    assert torch.isfinite(v.grad).all() and (out == 0).all()


def test_deterministic_given_seed_and_fps_start():
    cfg = _tiny(num_segments=20)
    a, b = build_model(cfg, seed=3).eval(), build_model(cfg, seed=3).eval()
    x = _cloud()
    torch.testing.assert_close(a(x), b(x), rtol=0, atol=0)
    torch.testing.assert_close(a(x), a(x), rtol=0, atol=0)
    c = build_model(cfg, seed=4).eval()
    assert not torch.allclose(a(x), c(x))
    state = torch.get_rng_state()
    build_model(cfg, seed=5)
    assert torch.equal(state, torch.get_rng_state())  # caller's RNG untouched


@pytest.mark.parametrize("backend", ["numba", "torch"])
def test_cached_groups_equal_uncached_forward(backend):
    cfg = _tiny(num_segments=20, ops_backend=backend)
    model = build_model(cfg, seed=0).eval()
    x = _cloud(3)
    per_sample = [compute_groups(x[i].numpy(), cfg) for i in range(3)]
    groups = SAGroups.stack(per_sample)
    assert groups.batched and groups.batch_size == 3
    assert groups.centers[0].dtype == np.int32
    torch.testing.assert_close(model(x, groups=groups), model(x), rtol=0, atol=0)
    batched = compute_groups(x, cfg)  # tensors in, tensors out
    for a, b in zip(batched.centers + batched.neighbors, groups.centers + groups.neighbors):
        assert np.array_equal(a.numpy(), b)
    restored = SAGroups.from_arrays(groups.to_arrays())
    torch.testing.assert_close(model(x, groups=restored), model(x), rtol=0, atol=0)
    with pytest.raises(ValueError):
        model(x[:2], groups=groups)
    torch.testing.assert_close(model(x[:1], groups=per_sample[0]), model(x[:1]), rtol=0, atol=0)


def test_backends_give_the_same_groups():
    x = _cloud(2, 300).numpy()
    cfg = _tiny()
    a, b = compute_groups(x, cfg, backend="numba"), compute_groups(x, cfg, backend="torch")
    for u, v in zip(a.centers + a.neighbors, b.centers + b.neighbors):
        assert np.array_equal(u, v)


def test_config_json_round_trip_and_validation():
    cfg = ModelConfig(kind="multipath", num_strokes=5).with_encoder("small")
    text = json.dumps(cfg.to_dict())
    assert ModelConfig.from_dict(json.loads(text)) == cfg
    assert ModelConfig.from_dict(ModelConfig().to_dict()) == ModelConfig()
    with pytest.raises(InputError):
        ModelConfig.from_dict({"kind": "segments", "bogus": 1})
    with pytest.raises(InputError):
        ModelConfig(kind="gan")
    with pytest.raises(InputError):
        EncoderConfig.preset("huge")


def test_bf16_autocast_forward_runs_and_stays_close():
    cfg = _tiny(num_segments=20)
    model = build_model(cfg, seed=0).eval()
    x = _cloud()
    with torch.no_grad():
        ref = model(x)
        with torch.autocast("cpu", dtype=torch.bfloat16):
            low = model(x)
    assert low.dtype == torch.float32
    assert (low - ref).abs().max() < 0.1 * ref.abs().max()


def _plain_sa(sa, xyz, feats, centers, neighbors):
    """The reference layout: group [rel xyz, feats], every layer Linear-BN-ReLU, then max."""
    b = torch.arange(xyz.shape[0])[:, None, None]
    new_xyz = xyz[b[..., 0], centers]
    grouped = xyz[b, neighbors] - new_xyz[:, :, None]
    if feats is not None:
        grouped = torch.cat([grouped, feats[b, neighbors]], -1)
    y = grouped.reshape(-1, grouped.shape[-1])
    for layer in sa.mlp.layers:
        y = torch.relu(layer.bn(layer.linear(y)))
    return new_xyz, y.reshape(*grouped.shape[:-1], -1).amax(2)


@pytest.mark.parametrize("with_feats", [False, True])
def test_set_abstraction_equals_plain_layout(with_feats):
    from paintnet.model.pointnet2 import SetAbstraction

    torch.manual_seed(0)
    c_in = 5 if with_feats else 0
    sa = SetAbstraction(c_in, (8, 6)).double()
    xyz = torch.rand(2, 40, 3, dtype=torch.float64)
    feats = torch.randn(2, 40, 5, dtype=torch.float64, requires_grad=True) if with_feats else None
    centers = torch.randint(0, 40, (2, 10))
    neighbors = torch.randint(0, 40, (2, 10, 7))
    out = sa(xyz, feats, centers, neighbors)[1]
    ref = _plain_sa(sa, xyz, feats, centers, neighbors)[1]
    torch.testing.assert_close(out, ref)
    w = torch.randn_like(out)
    grads = torch.autograd.grad((out * w).sum(), list(sa.parameters()))
    grads_ref = torch.autograd.grad((ref * w).sum(), list(sa.parameters()))
    for g, r in zip(grads, grads_ref):
        torch.testing.assert_close(g, r)
    sa.eval()  # BatchNorm folded into the Linear, amax pooling
    with torch.no_grad():
        out = sa(xyz, feats, centers, neighbors)[1]
        ref = _plain_sa(sa, xyz, feats, centers, neighbors)[1]
    torch.testing.assert_close(out, ref)
