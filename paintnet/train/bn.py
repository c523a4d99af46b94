"""BatchNorm between training and inference: recomputed running statistics, frozen layers.

A BatchNorm layer in train mode normalises with its batch's statistics and in eval mode with
running ones (an exponential average over the last steps). With batches of 8 parts of five
categories the two differ: ``paintnet-synth5-v1``'s last training checkpoint scored validation
PCD 316.9 in eval mode, 215.9 once its running statistics were recomputed over 800 training
parts, and on 390 of its own training parts its eval-mode loss was 0.144 against the 0.100
its training steps saw (docs/TRAINING.md). Fine-tuning with ``TrainConfig.freeze_batchnorm``
closes that gap: the statistics are recomputed once (:func:`recompute_batchnorm`), then every
step normalises with them (:func:`freeze_batchnorm`), so the network the steps improve is the one
validation and inference run.
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

import torch
from torch import nn

if TYPE_CHECKING:
    from paintnet.model.samples import SampleSet

log = logging.getLogger(__name__)

RECOMPUTE_SAMPLES = 1000
"""Training samples :func:`recompute_batchnorm` averages over by default."""


def batchnorm_layers(model: nn.Module) -> list[nn.modules.batchnorm._BatchNorm]:
    return [m for m in model.modules() if isinstance(m, nn.modules.batchnorm._BatchNorm)]


def freeze_batchnorm(model: nn.Module) -> int:
    """Put every BatchNorm layer of ``model`` in eval mode (running statistics, not updated);
    the rest keeps its mode. Returns how many layers; call it after each ``model.train()``."""
    layers = batchnorm_layers(model)
    for m in layers:
        m.eval()
    return len(layers)


def recompute_batchnorm(
    model: nn.Module,
    samples: SampleSet,
    device: torch.device,
    precision: str,
    max_samples: int = RECOMPUTE_SAMPLES,
    batch_size: int = 16,
) -> int:
    """Replace every BatchNorm layer's running statistics by their plain average over forward
    passes of the first ``max_samples`` of ``samples``, in train mode without gradients; the
    layers' momentum and the model's mode are restored. Returns the samples used (0: ``model``
    has no BatchNorm, nothing changed; a last batch of one sample is left out)."""
    from paintnet.predict import forward

    layers = batchnorm_layers(model)
    n = min(len(samples), max_samples)
    if not layers or n < 2:
        return 0
    momenta = [m.momentum for m in layers]
    was_training = model.training
    for m in layers:
        m.reset_running_stats()
        m.momentum = None  # cumulative average over the passes below
    model.train()
    used = 0
    try:
        with torch.no_grad():
            for start in range(0, n, batch_size):
                idx = list(range(start, min(n, start + batch_size)))
                if len(idx) < 2:  # a BatchNorm1d over one sample has no statistics
                    break
                batch = samples.batch(idx, device)
                forward(model, batch["points"], batch["groups"], device, precision)
                used += len(idx)
    finally:
        for m, mom in zip(layers, momenta, strict=True):
            m.momentum = mom
        model.train(was_training)
    log.info("BatchNorm running statistics recomputed over %d training samples", used)
    return used
