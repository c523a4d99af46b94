"""The fused float32 BatchNorm (+ ReLU) against ``nn.BatchNorm1d`` + ReLU, computed in float64."""

import copy

import numba
import pytest
import torch
from torch import nn

from paintnet.model.batchnorm import batch_moments, batch_norm_act, batch_norm_max
from paintnet.model.build import ModelConfig, build_model, compute_groups
from paintnet.model.heads import normalize_directions
from paintnet.model.pointnet2 import LinearBNReLU


def _rel(a: torch.Tensor, b: torch.Tensor) -> float:
    a, b = a.detach().double(), b.detach().double()
    return float((a - b).norm() / b.norm().clamp_min(1e-30))


def _bn(c: int, momentum: float | None, seed: int) -> nn.BatchNorm1d:
    g = torch.Generator().manual_seed(seed)
    bn = nn.BatchNorm1d(c, momentum=momentum)
    with torch.no_grad():
        bn.weight.copy_(torch.rand(c, generator=g) + 0.5)
        bn.bias.copy_(torch.randn(c, generator=g))
    return bn


def _step(x, g, bn, relu, fused):
    x = x.clone().requires_grad_()
    if fused:
        y = batch_norm_act(x, bn, relu)
    else:
        y = bn(x)
        y = torch.relu(y) if relu else y
    y.backward(g)
    out = (y.detach(), x.grad, bn.weight.grad.clone(), bn.bias.grad.clone())
    bn.weight.grad = bn.bias.grad = None
    return out


@pytest.mark.parametrize("relu", [True, False])
@pytest.mark.parametrize("momentum", [0.1, None])
@pytest.mark.parametrize(("rows", "channels", "offset"), [(1000, 7, 0.0), (4099, 64, 3.0)])
def test_fused_equals_nn_batchnorm_in_float64(relu, momentum, rows, channels, offset):
    """Output, the three gradients and the running stats over three train steps, then eval."""
    ref = _bn(channels, momentum, seed=rows).double()
    fused = copy.deepcopy(ref).float()
    gen = torch.Generator().manual_seed(1)
    for _ in range(3):
        x = torch.randn(rows, channels, generator=gen) * 2 + offset
        g = torch.randn(rows, channels, generator=gen)
        want = _step(x.double(), g.double(), ref, relu, fused=False)
        got = _step(x, g, fused, relu, fused=True)
        for a, b in zip(got, want):
            assert a.dtype == torch.float32
            assert _rel(a, b) < 2e-6
        assert _rel(fused.running_mean, ref.running_mean) < 2e-6
        assert _rel(fused.running_var, ref.running_var) < 2e-6
        assert int(fused.num_batches_tracked) == int(ref.num_batches_tracked)
    ref.eval()
    fused.eval()
    x = torch.randn(rows, channels, generator=gen)
    with torch.no_grad():
        want = ref(x.double())
        want = torch.relu(want) if relu else want
        assert _rel(batch_norm_act(x, fused, relu), want) < 2e-6


@pytest.mark.parametrize("momentum", [0.1, None])
def test_fused_max_pool_equals_nn_batchnorm_then_max(momentum):
    """``max_k BN(x)[g, k]`` without writing ``BN(x)``: value, the three gradients, running stats;
    some γ negative, so the smallest input is the one selected there."""
    groups, k_rows, c = 97, 16, 24
    ref = _bn(c, momentum, seed=7).double()
    with torch.no_grad():
        ref.weight[::3] *= -1
    fused = copy.deepcopy(ref).float()
    gen = torch.Generator().manual_seed(8)
    for _ in range(3):
        x = torch.randn(groups, k_rows, c, generator=gen) * 2 + 1
        g = torch.randn(groups, c, generator=gen)
        outs = []
        for bn, fuse in ((ref, False), (fused, True)):
            xi = x.to(bn.weight.dtype).requires_grad_()
            if fuse:
                y = batch_norm_max(xi, bn)
                assert y is not None
            else:
                y = bn(xi.view(-1, c)).view(groups, k_rows, c).max(dim=1).values
            y.backward(g.to(y.dtype))
            outs.append((y.detach(), xi.grad, bn.weight.grad.clone(), bn.bias.grad.clone()))
            bn.weight.grad = bn.bias.grad = None
        for a, b in zip(*outs[::-1]):
            assert _rel(b, a) < 2e-6
        assert _rel(fused.running_mean, ref.running_mean) < 2e-6
        assert _rel(fused.running_var, ref.running_var) < 2e-6
    fused.eval()
    assert batch_norm_max(x, fused) is None  # eval: the caller folds BN into the Linear


@pytest.mark.parametrize("pooled", [False, True])
def test_shift_enters_only_the_running_mean(pooled):
    """A Linear's bias left out of ``x``: outputs and gradients as with ``x + shift``, the
    running mean of ``x + shift``, and a zero gradient for the shift."""
    gen = torch.Generator().manual_seed(9)
    x = torch.randn(64, 8, 6, generator=gen)
    shift = (torch.randn(6, generator=gen) * 5).requires_grad_()
    g = torch.randn(64, 6 if pooled else 8 * 6, generator=gen)
    ref, fused = _bn(6, 0.1, seed=1).double(), _bn(6, 0.1, seed=1)
    xr = (x.double() + shift.detach().double()).requires_grad_()
    xf = x.clone().requires_grad_()
    if pooled:
        want = ref(xr.view(-1, 6)).view(64, 8, 6).max(dim=1).values
        got = batch_norm_max(xf, fused, shift)
    else:
        want = ref(xr.view(-1, 6)).relu().view(64, -1)
        got = batch_norm_act(xf.view(-1, 6), fused, True, shift).view(64, -1)
    want.backward(g.double())
    got.backward(g)
    assert _rel(got, want) < 2e-6 and _rel(xf.grad, xr.grad) < 2e-6
    assert _rel(fused.weight.grad, ref.weight.grad) < 2e-6
    assert _rel(fused.running_mean, ref.running_mean) < 2e-6
    assert torch.equal(shift.grad, torch.zeros(6))


def test_moments_are_centred_and_match_float64():
    """A large offset over a small spread: a one-pass ``E[x²] − E[x]²`` would lose it all."""
    gen = torch.Generator().manual_seed(0)
    x = torch.randn(20011, 5, generator=gen) * 0.01 + 1000.0
    mean, var = batch_moments(x.numpy())
    x64 = x.double()
    torch.testing.assert_close(torch.from_numpy(mean), x64.mean(0), rtol=1e-12, atol=0)
    torch.testing.assert_close(torch.from_numpy(var), x64.var(0, unbiased=False), rtol=1e-4, atol=0)


def test_result_does_not_depend_on_the_thread_count():
    x = torch.randn(3001, 48, generator=torch.Generator().manual_seed(2)) * 3 + 1
    g = torch.randn(3001, 48, generator=torch.Generator().manual_seed(3))
    threads = torch.get_num_threads()
    outs = []
    try:
        for n in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
            torch.set_num_threads(n)
            outs.append(_step(x, g, _bn(48, 0.1, seed=0), True, fused=True))
    finally:
        torch.set_num_threads(threads)
    for a, b in zip(*outs):
        assert torch.equal(a, b)


def test_no_running_stats_and_fallbacks_behave_like_nn():
    gen = torch.Generator().manual_seed(4)
    x = torch.randn(300, 6, generator=gen)
    bn = nn.BatchNorm1d(6, track_running_stats=False).eval()  # batch stats even in eval
    assert bn.running_mean is None
    torch.testing.assert_close(batch_norm_act(x, bn, True), torch.relu(bn(x)))
    train = nn.BatchNorm1d(6)
    with pytest.raises(ValueError, match="more than 1 value"):
        batch_norm_act(x[:1], train, True)  # a single row goes to nn, which refuses it
    x64 = x.double()  # another dtype: exactly nn
    torch.testing.assert_close(
        batch_norm_act(x64, copy.deepcopy(train).double(), False), train.double()(x64)
    )


def test_state_dict_keys_are_those_of_linear_and_batchnorm():
    keys = set(LinearBNReLU(3, 8).state_dict())
    want = {f"linear.{k}" for k in nn.Linear(3, 8).state_dict()}
    want |= {f"bn.{k}" for k in nn.BatchNorm1d(8).state_dict()}
    assert keys == want


def _planner_float64(model, pts, groups):
    """The planner's forward in float64 (its head casts to float32 by design, so it is spelled
    out here: the same layers and the same direction normalisation)."""
    head = model.head
    raw = head.out(head.mlp(model.encoder(pts.double(), groups)))
    raw = raw.view(pts.shape[0], head.items, head.poses_per_item, 6)
    dirs = normalize_directions(torch.tanh(raw[..., 3:]), head.weight_orient, head.eps)
    return torch.cat([raw[..., :3], dirs], -1)


def test_tiny_model_training_step_matches_float64():
    """One train step of a tiny planner (fused BatchNorm, float32) against the same step in
    float64 with ``nn.BatchNorm1d``: outputs, every gradient, and the eval output after an SGD
    step (which uses the updated running stats). ``nn.BatchNorm1d`` in float32 was measured
    2e-3 (outputs) and 9e-2 (gradients) from float64 on this model, the fused one 2e-5 and
    5e-3; the gradient tolerance covers the head's own float32 ``nn`` BatchNorm over 8 rows."""
    cfg = ModelConfig(num_segments=12, lambda_points=4, hidden=(32, 32), dropout=0.0)
    cfg = cfg.with_encoder("tiny")
    gen = torch.Generator().manual_seed(5)
    pts = torch.rand(8, 256, 3, generator=gen) * 2 - 1
    pts = pts * (0.3 + 0.7 * torch.rand(8, 1, 3, generator=gen))  # distinct parts
    groups = compute_groups(pts.numpy(), cfg).to_torch()
    target = torch.randn(8, 12, 4, 6, generator=gen)
    model = build_model(cfg, seed=0).train()
    ref = copy.deepcopy(model).double()
    results = []
    for net, out in ((model, model(pts, groups=groups)), (ref, _planner_float64(ref, pts, groups))):
        opt = torch.optim.SGD(net.parameters(), lr=0.1)
        (out - target.to(out.dtype)).square().mean().backward()
        grad = torch.cat([p.grad.flatten() for p in net.parameters()])
        opt.step()
        net.eval()
        with torch.no_grad():
            after = net(pts, groups=groups) if net is model else _planner_float64(net, pts, groups)
        results.append((out.detach(), grad, after))
    (out, grad, after), (out64, grad64, after64) = results
    assert out.dtype == torch.float32
    assert _rel(out, out64) < 2e-4
    assert _rel(grad, grad64) < 2e-2
    assert _rel(after, after64) < 1e-3
    for (name, buf), buf64 in zip(model.named_buffers(), ref.buffers()):
        if buf.is_floating_point():
            assert _rel(buf, buf64) < 1e-4, name
        else:
            assert torch.equal(buf, buf64), name
