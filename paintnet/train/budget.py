"""Time-budgeted training: the wall clock, not an epoch count, decides how long a run lasts.

With ``TrainConfig.time_budget_min`` set, the run's clock starts when training is asked for
(data loading and preprocessing count: the budget is what the user waits). Two things follow
from it:

* **the learning rate**, set before every epoch from the share of the budget used so far:
  cosine from ``lr`` down to ``lr · BUDGET_LR_FLOOR`` at the deadline, so a run on a busy
  machine still anneals fully, just over fewer epochs;
* **the number of epochs**: after each epoch the trainer asks :meth:`Budget.fits_another`
  whether one more epoch (at the mean pace so far, validation included) and a final validation
  still fit; when not, that epoch is the last — it is validated, ``best.pt``/``last.pt`` are
  written and the run ends cleanly. ``epochs`` stays an upper bound.

A resumed run continues with what is left of its budget (the used seconds travel in
``last.pt``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

BUDGET_LR_FLOOR = 0.02
"""LR at the deadline, as a share of the starting LR."""


def budget_lr_factor(used_fraction: float) -> float:
    """Cosine from 1 at the start to ``BUDGET_LR_FLOOR`` at (and after) the deadline."""
    p = min(max(float(used_fraction), 0.0), 1.0)
    return BUDGET_LR_FLOOR + (1.0 - BUDGET_LR_FLOOR) * 0.5 * (1.0 + math.cos(math.pi * p))


@dataclass
class Budget:
    """A wall-clock budget of ``seconds``; ``used_before_s`` were spent before a resume."""

    seconds: float
    used_before_s: float = 0.0
    start: float = field(default_factory=time.perf_counter)
    epochs_done: int = 0
    fit_start_s: float | None = None
    last_val_s: float = 0.0

    def __post_init__(self) -> None:
        if not self.seconds > 0:
            raise ValueError(f"time budget must be positive, got {self.seconds} s")

    def used(self, now: float | None = None) -> float:
        """Seconds of the budget used so far (this process plus before a resume)."""
        return self.used_before_s + ((time.perf_counter() if now is None else now) - self.start)

    def lr_factor(self, now: float | None = None) -> float:
        return budget_lr_factor(self.used(now) / self.seconds)

    def epoch_done(self) -> None:
        """Count an epoch of this process (``last_val_s``: set after each validation)."""
        if self.fit_start_s is None:
            raise RuntimeError("call start_fit() before counting epochs")
        self.epochs_done += 1

    def start_fit(self, now: float | None = None) -> None:
        """Mark the start of the epochs (after data loading), where the pace is measured from."""
        self.fit_start_s = self.used(now)

    def fits_another(self, now: float | None = None) -> bool:
        """Whether one more epoch at the mean pace so far plus a final validation still end
        within the budget."""
        used = self.used(now)
        if self.epochs_done == 0 or self.fit_start_s is None:
            return used < self.seconds
        pace = (used - self.fit_start_s) / self.epochs_done
        return used + pace + self.last_val_s <= self.seconds
