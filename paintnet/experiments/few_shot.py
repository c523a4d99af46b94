"""``few-shot`` (Fig. 6): fine-tuning vs scratch on 5–50 % of the containers training split."""

from __future__ import annotations

from typing import Any

from paintnet.experiments.runner import Experiment
from paintnet.experiments.transfer import transfer_study

NAME = "few-shot"
TITLE = "Few-shot (Fig. 6)"


def run(exp: Experiment) -> dict[str, Any]:
    b = exp.budget
    epochs = tuple(sorted({max(1, round(b.epochs * f)) for f in b.few_shot_epoch_factors}))
    return transfer_study(exp, NAME, TITLE, b.few_shot_fractions, epochs)
