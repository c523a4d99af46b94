"""The fast CPU training path: glibc keeps freed memory (results unchanged), compile modes."""

import json
import os
import subprocess
import sys
import textwrap

import pytest
import torch

from paintnet.errors import InputError
from paintnet.runtime import ALLOCATOR_ENV, keep_freed_memory, resolve_compile
from paintnet.train.config import build_config

STEP = textwrap.dedent(
    """
    import json, sys, torch
    from paintnet.losses import paintnet_loss
    from paintnet.model.build import ModelConfig, build_model, compute_groups
    from paintnet.runtime import keep_freed_memory
    applied = keep_freed_memory()
    torch.set_num_threads(1)
    cfg = ModelConfig(num_segments=40, hidden=(32, 32), dropout=0.0).with_encoder("tiny")
    g = torch.Generator().manual_seed(0)
    pts = torch.rand(4, 256, 3, generator=g) * 2 - 1
    gt = torch.randn(4, 44, 4, 6, generator=g)
    model = build_model(cfg, seed=0).train()
    groups = compute_groups(pts, cfg)
    out = []
    for _ in range(3):  # later steps reuse freed blocks (stale bytes, not zeros)
        loss = paintnet_loss(model(pts, groups=groups), gt, torch.tensor([40, 44, 30, 41]))[0]
        model.zero_grad()
        loss.backward()
        grad = torch.cat([p.grad.flatten() for p in model.parameters()])
        out.append([loss.item(), grad.double().sum().item(), grad.abs().double().sum().item()])
    print(json.dumps({"applied": applied, "values": out}))
    """
)


def _run_step(system_malloc: bool) -> dict:
    env = dict(os.environ)
    env.pop(ALLOCATOR_ENV, None)
    if system_malloc:
        env[ALLOCATOR_ENV] = "system"
    proc = subprocess.run(
        [sys.executable, "-c", STEP], capture_output=True, text=True, env=env, check=True
    )
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc mallopt is Linux-only")
def test_keeping_freed_memory_leaves_every_value_unchanged():
    kept, system = _run_step(False), _run_step(True)
    assert system["applied"] is False
    assert kept["applied"] is True
    assert kept["values"] == system["values"]  # bit for bit, all three steps


def test_keep_freed_memory_is_idempotent():
    assert keep_freed_memory() == keep_freed_memory()


def test_compile_auto_stays_off_until_compiled_equals_eager():
    cpu, cuda = torch.device("cpu"), torch.device("cuda", 0)
    assert resolve_compile("auto", cpu, "bf16") is False
    assert resolve_compile("auto", cuda, "bf16") is False
    assert resolve_compile("on", cpu, "fp32") is True
    assert resolve_compile("off", cpu, "bf16") is False
    with pytest.raises(ValueError):
        resolve_compile("yes", cpu, "fp32")


def test_compile_is_a_config_value_with_a_flag():
    assert build_config("paper-cuboids").compile == "auto"
    assert build_config("quick").compile == "auto"
    assert build_config("paper-cuboids", compile="off").compile == "off"
    with pytest.raises(InputError):
        build_config("quick", compile="fast")
