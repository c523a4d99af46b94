"""An exponential moving average (EMA) of the weights: what a run validates and saves as best.

A model trained for a fixed wall-clock budget ends while its weights still move with every
step; the average of the last few hundred steps' weights is a smoother estimate of where they
are heading (Polyak averaging). With ``TrainConfig.ema_decay = d`` the trainer keeps a copy of
the network whose parameters follow ``ema ← d·ema + (1 − d)·w`` after every optimiser step; the
copy is what validation measures, what selects ``best.pt`` and what ``best.pt`` holds, so
``evaluate`` and ``predict`` use it without knowing. ``last.pt`` keeps the live weights (to go on
training) and the EMA state, so a resumed run continues the same average.

Early on the average is shortened (decay ``min(d, (1 + n)/(10 + n))`` after n updates), so it
is not dominated by the initial weights. BatchNorm running statistics are averaged the same way
(integer buffers, the batch counters, are copied).
"""

from __future__ import annotations

import copy
from typing import Any

import torch
from torch import nn


def ema_decay_at(decay: float, updates: int) -> float:
    """The decay applied at update number ``updates`` (1-based): warm-up, then ``decay``."""
    return min(float(decay), (1.0 + updates) / (10.0 + updates))


class WeightEMA:
    """A frozen copy of ``model`` whose parameters and float buffers track it as an EMA."""

    def __init__(self, model: nn.Module, decay: float):
        if not 0.0 < decay < 1.0:
            raise ValueError(f"EMA decay must be in (0, 1), got {decay}")
        self.decay = float(decay)
        self.updates = 0
        self.model = copy.deepcopy(model)
        self.model.requires_grad_(False)

    @torch.no_grad()
    def update(self, model: nn.Module) -> None:
        """One step of the average towards ``model``'s current weights."""
        self.updates += 1
        w = 1.0 - ema_decay_at(self.decay, self.updates)
        mine: list[torch.Tensor] = list(self.model.parameters())
        theirs = [p.detach() for p in model.parameters()]
        torch._foreach_lerp_(mine, theirs, w)
        for b_ema, b in zip(self.model.buffers(), model.buffers(), strict=True):
            if b_ema.dtype.is_floating_point:
                b_ema.lerp_(b, w)
            else:
                b_ema.copy_(b)

    def state_dict(self) -> dict[str, Any]:
        return {"model": self.model.state_dict(), "updates": self.updates, "decay": self.decay}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.model.load_state_dict(state["model"])
        self.updates = int(state["updates"])
