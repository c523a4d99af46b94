"""Weight EMA (``TrainConfig.ema_decay``): the average against a slow per-tensor version, and a
run that validates, selects and saves the averaged weights and resumes them exactly."""

from __future__ import annotations

import torch
from torch import nn

from paintnet.train.checkpoint import load_checkpoint
from paintnet.train.config import build_config
from paintnet.train.ema import WeightEMA, ema_decay_at
from paintnet.train.loop import resume, train


def _net() -> nn.Module:
    torch.manual_seed(0)
    return nn.Sequential(nn.Linear(3, 4), nn.BatchNorm1d(4), nn.Linear(4, 2))


def test_ema_follows_the_slow_average():
    net, decay = _net(), 0.9
    ema = WeightEMA(net, decay)
    slow = {
        k: v.clone().double() if v.dtype.is_floating_point else v.clone()
        for k, v in net.state_dict().items()
    }
    opt = torch.optim.SGD(net.parameters(), lr=0.1)
    for n in range(1, 8):
        net(torch.randn(5, 3)).square().sum().backward()
        opt.step()
        opt.zero_grad()
        ema.update(net)
        d = ema_decay_at(decay, n)
        for k, v in net.state_dict().items():
            if v.dtype.is_floating_point:
                slow[k] = d * slow[k] + (1 - d) * v.double()
            else:
                slow[k] = v.clone()
    got = ema.model.state_dict()
    for k, v in slow.items():
        assert torch.allclose(got[k].to(v.dtype), v, atol=1e-6), k
    # it really averages: the EMA differs from the live weights it follows
    assert not torch.allclose(got["0.weight"], net.state_dict()["0.weight"])
    assert all(not p.requires_grad for p in ema.model.parameters())


def test_decay_warms_up_then_holds():
    assert ema_decay_at(0.999, 1) == 2 / 11
    assert ema_decay_at(0.999, 10**6) == 0.999


def _tiny(**kw):
    values = {"categories": "boxes", "eval_every": 1, "precision": "fp32", "ema_decay": 0.9}
    return build_config("tiny", **{**values, **kw})


def test_run_saves_the_average_as_best_and_resumes_it(box_root, tmp_path):
    straight = tmp_path / "straight"
    train(_tiny(epochs=3), box_root, straight)
    split = tmp_path / "split"
    train(_tiny(epochs=1), box_root, split)
    # after one epoch best.pt is that epoch, and it holds the average, not the live weights
    best, last = load_checkpoint(split / "best.pt"), load_checkpoint(split / "last.pt")
    assert best["epoch"] == last["epoch"] == 1
    floats = [k for k, v in best["model"].items() if v.dtype.is_floating_point]
    for k in floats:
        assert torch.equal(best["model"][k], last["extra"]["ema"]["model"][k]), k
    assert any(not torch.equal(best["model"][k], last["model"][k]) for k in floats)
    assert "val_pcd_live" in (split / "log.csv").read_text().splitlines()[0]
    resume(split, epochs=3)
    a, b = load_checkpoint(straight / "last.pt"), load_checkpoint(split / "last.pt")
    ema_a, ema_b = a["extra"]["ema"], b["extra"]["ema"]
    assert ema_a["updates"] == ema_b["updates"] == a["step"]
    for k in ema_a["model"]:
        assert torch.equal(ema_a["model"][k], ema_b["model"][k]), k
