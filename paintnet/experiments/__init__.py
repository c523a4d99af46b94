"""The paper's studies (§V–VI) reproduced on any PaintNet-layout data, at a chosen budget.

Each study is one module with ``NAME``, ``TITLE`` and ``run(experiment) -> dict``; it trains what it
needs through the shared :class:`~paintnet.experiments.runner.Experiment` (runs are shared between
studies and resumed when rerun) and writes ``OUT/<name>/results.json``, ``results.md`` and plots.

=============  ============================================================================
study          what it reproduces
=============  ============================================================================
segments       Tables III/IV: PCD and PC per category, point-wise / multi-path / λ=10 / λ=4,
               plus the raster baseline's PC
concatenation  Fig. 4: strokes and PC with/without attraction and overlap, before/after
               joining, τ sensitivity
joint          Fig. 5: containers-only vs a model trained on all four categories
few-shot       Fig. 6: fine-tuning from the other three categories vs scratch, 5–50 % data
convergence    Fig. 7: the same with a 90 % shorter schedule
lambda         Fig. 8: PCD against λ and overlap at a fixed number of predicted poses
=============  ============================================================================
"""

from __future__ import annotations

import importlib
from types import ModuleType

STUDIES: dict[str, str] = {
    "segments": "segments",
    "concatenation": "concatenation",
    "joint": "joint",
    "few-shot": "few_shot",
    "convergence": "convergence",
    "lambda": "sensitivity",
}


def study_module(name: str) -> ModuleType:
    """The module of study ``name`` (a key of :data:`STUDIES`)."""
    from paintnet.errors import InputError

    if name not in STUDIES:
        raise InputError(f"unknown experiment {name!r}; choose from {', '.join(STUDIES)} or all")
    return importlib.import_module(f"paintnet.experiments.{STUDIES[name]}")
