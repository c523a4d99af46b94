"""Frozen BatchNorm fine-tuning (``TrainConfig.freeze_batchnorm``): recomputed running
statistics against a slow per-batch average, frozen layers that train as they infer, and a run
that recomputes once and never moves them again."""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from paintnet.train.bn import batchnorm_layers, freeze_batchnorm, recompute_batchnorm
from paintnet.train.checkpoint import load_checkpoint
from paintnet.train.config import build_config
from paintnet.train.loop import train


class _Samples:
    """Enough of a SampleSet for :func:`recompute_batchnorm`: fixed random clouds."""

    def __init__(self, n: int, seed: int = 0):
        g = torch.Generator().manual_seed(seed)
        self.points = torch.randn(n, 5, 3, generator=g) * 2.0 + 1.0

    def __len__(self) -> int:
        return len(self.points)

    def batch(self, idx, device):
        return {"points": self.points[idx].to(device), "groups": None}


class _Net(nn.Module):
    """A per-point layer and a per-part head, each with a BatchNorm (as the planner has)."""

    def __init__(self):
        super().__init__()
        torch.manual_seed(0)
        self.point = nn.Linear(3, 4)
        self.bn_point = nn.BatchNorm1d(4)
        self.head = nn.Linear(4, 2)
        self.bn_head = nn.BatchNorm1d(2)

    def forward(self, points, groups=None):
        b, n, _ = points.shape
        x = self.bn_point(self.point(points).reshape(b * n, 4)).reshape(b, n, 4)
        return self.bn_head(self.head(torch.relu(x).max(dim=1).values))


def test_recomputed_statistics_are_the_plain_average_of_the_batches():
    net, samples = _Net(), _Samples(37)
    net.eval()
    used = recompute_batchnorm(net, samples, torch.device("cpu"), "fp32", max_samples=30,
                               batch_size=8)  # fmt: skip
    assert used == 30 and not net.training
    assert net.bn_point.momentum == 0.1 and net.bn_head.momentum == 0.1  # restored
    # the slow version: batches 0-7, 8-15, 16-23, 24-29 of the first 30 samples, each batch's
    # mean and unbiased variance, averaged over the batches with equal weight
    ref = _Net()
    pm, pv, hm, hv = [], [], [], []
    with torch.no_grad():
        for s in range(0, 30, 8):
            p = samples.points[s : min(30, s + 8)]
            b, n, _ = p.shape
            x = ref.point(p).reshape(b * n, 4)
            pm.append(x.mean(0))
            pv.append(x.var(0, unbiased=True))
            xn = (x - x.mean(0)) / torch.sqrt(x.var(0, unbiased=False) + ref.bn_point.eps)
            h = ref.head(torch.relu(xn.reshape(b, n, 4)).max(dim=1).values)
            hm.append(h.mean(0))
            hv.append(h.var(0, unbiased=True))
    for got, want in ((net.bn_point.running_mean, pm), (net.bn_point.running_var, pv),
                      (net.bn_head.running_mean, hm), (net.bn_head.running_var, hv)):  # fmt: skip
        np.testing.assert_allclose(got.numpy(), torch.stack(want).mean(0).numpy(), rtol=1e-5,
                                   atol=1e-6)  # fmt: skip
    assert int(net.bn_head.num_batches_tracked) == 4


def test_a_frozen_network_trains_as_it_infers_and_keeps_its_statistics():
    net, samples = _Net(), _Samples(16)
    recompute_batchnorm(net, samples, torch.device("cpu"), "fp32")
    before = {k: v.clone() for k, v in net.state_dict().items() if "running" in k}
    net.train()
    assert freeze_batchnorm(net) == 2
    assert net.training and not net.bn_head.training and net.point.training
    x = samples.points[:4]
    train_out = net(x)
    train_out.sum().backward()  # a training step's forward and backward
    net.eval()
    assert torch.allclose(train_out, net(x))  # the same function as inference
    for k, v in net.state_dict().items():
        if "running" in k:
            assert torch.equal(v, before[k]), k
    assert batchnorm_layers(nn.Linear(2, 2)) == []
    assert recompute_batchnorm(nn.Linear(3, 2), samples, torch.device("cpu"), "fp32") == 0


def test_a_run_recomputes_once_then_never_moves_the_statistics(box_root, tmp_path):
    """Fine-tuning with frozen BatchNorm from a run: best.pt and last.pt hold the statistics
    the run recomputed at its start, for every epoch."""
    base = {"categories": "boxes", "eval_every": 1, "precision": "fp32"}
    first = tmp_path / "first"
    train(build_config("tiny", epochs=1, **base), box_root, first)
    tuned = tmp_path / "tuned"
    cfg = build_config("tiny", epochs=2, init_from=str(first), freeze_batchnorm=True, **base)
    train(cfg, box_root, tuned)
    src = load_checkpoint(first / "last.pt")["model"]
    last = load_checkpoint(tuned / "last.pt")
    assert last["config"]["freeze_batchnorm"] is True
    stats = [k for k in last["model"] if k.endswith(("running_mean", "running_var"))]
    assert stats
    # recomputed: not the source run's statistics ...
    assert any(not torch.equal(last["model"][k], src[k]) for k in stats)
    # ... and not updated by any step after that: the average over the first training batches
    ep1 = tmp_path / "ep1"
    train(build_config("tiny", epochs=1, init_from=str(first), freeze_batchnorm=True, **base),
          box_root, ep1)  # fmt: skip
    one = load_checkpoint(ep1 / "last.pt")["model"]
    for k in stats:
        assert torch.equal(last["model"][k], one[k]), k
    weights = [k for k, v in one.items() if v.is_floating_point() and k not in stats]
    assert any(not torch.equal(last["model"][k], one[k]) for k in weights)  # the steps train
