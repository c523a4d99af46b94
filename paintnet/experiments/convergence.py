"""``convergence`` (Fig. 7): fine-tuning vs scratch with a 90 % shorter schedule."""

from __future__ import annotations

from typing import Any

from paintnet.experiments.runner import Experiment
from paintnet.experiments.transfer import transfer_study

NAME = "convergence"
TITLE = "Convergence speed (Fig. 7)"


def run(exp: Experiment) -> dict[str, Any]:
    b = exp.budget
    return transfer_study(exp, NAME, TITLE, b.convergence_fractions, (b.short_epochs(),))
