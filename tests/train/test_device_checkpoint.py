"""Device/precision selection and machine-independent checkpoints."""

from __future__ import annotations

import random

import numpy as np
import pytest
import torch

from paintnet.errors import InputError
from paintnet.runtime import (
    autocast,
    cpu_has_bf16,
    resolve_device,
    resolve_precision,
    set_rng_state,
)
from paintnet.train import checkpoint as ck


def test_precision_auto_follows_the_cpu():
    cpu = torch.device("cpu")
    assert resolve_precision("auto", cpu) == ("bf16" if cpu_has_bf16() else "fp32")
    assert resolve_precision("fp32", cpu) == "fp32"
    assert resolve_precision("bf16", cpu) == "bf16"
    with pytest.raises(ValueError):
        resolve_precision("fp16", cpu)
    assert resolve_device("cpu").type == "cpu"
    if not torch.cuda.is_available():
        assert resolve_device("auto").type == "cpu"


def test_autocast_bf16_only_when_asked():
    lin = torch.nn.Linear(4, 4)
    x = torch.randn(2, 4)
    with autocast(torch.device("cpu"), "bf16"):
        assert lin(x).dtype == torch.bfloat16
    with autocast(torch.device("cpu"), "fp32"):
        assert lin(x).dtype == torch.float32


def test_checkpoint_loads_weights_only_on_cpu_and_restores_rng(tmp_path):
    model = torch.nn.Sequential(torch.nn.Linear(3, 5), torch.nn.BatchNorm1d(5))
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    model(torch.randn(4, 3)).sum().backward()
    opt.step()
    sched = torch.optim.lr_scheduler.StepLR(opt, 2, 0.5)
    random.seed(1)
    np.random.seed(2)  # noqa: NPY002
    torch.manual_seed(3)
    path = tmp_path / "c.pt"
    ck.save_checkpoint(
        path,
        model=model.state_dict(),
        optimizer=opt.state_dict(),
        scheduler=sched.state_dict(),
        config={"a": [1, 2], "b": None},
        epoch=3,
        step=9,
        extra={"best": {"epoch": 2, "metric": 1.5}},
    )
    expected = (random.random(), np.random.rand(), torch.rand(1))  # noqa: NPY002
    raw = torch.load(path, map_location="cpu", weights_only=True)  # no pickled classes
    assert isinstance(raw["config_json"], str)
    loaded = ck.load_checkpoint(path)
    assert loaded["config"] == {"a": [1, 2], "b": None} and loaded["epoch"] == 3
    for k, v in model.state_dict().items():
        assert torch.equal(loaded["model"][k], v)
    set_rng_state(loaded["rng"])
    assert (random.random(), np.random.rand()) == expected[:2]  # noqa: NPY002
    assert torch.equal(torch.rand(1), expected[2])
    opt2 = torch.optim.Adam(model.parameters(), lr=1e-3)
    opt2.load_state_dict(loaded["optimizer"])
    torch.optim.lr_scheduler.StepLR(opt2, 2, 0.5).load_state_dict(loaded["scheduler"])


def test_foreign_or_missing_checkpoints_are_input_errors(tmp_path):
    with pytest.raises(InputError):
        ck.load_checkpoint(tmp_path / "none.pt")
    torch.save({"x": torch.zeros(1)}, tmp_path / "other.pt")
    with pytest.raises(InputError):
        ck.load_checkpoint(tmp_path / "other.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(InputError):
        ck.load_checkpoint(tmp_path / "junk.pt")
