"""``paintnet plan``: a learned sketch made into a program that paints the whole part.

predict → join (the sketch) → refine (:mod:`~paintnet.plan.refine`, surface-true strokes) →
complete (:mod:`~paintnet.plan.complete`, added passes and per-stroke speeds on the linear film
operator of :mod:`~paintnet.plan.film`) → order (:mod:`~paintnet.plan.order`) → timing →
report (:mod:`~paintnet.plan.report`). Keep-out zones: :mod:`~paintnet.plan.keepout`. The
library entry point is :func:`~paintnet.plan.pipeline.plan_part`; docs/PLANNING.md describes
each stage and what it contributes.
"""

from paintnet.plan.complete import CompleteConfig, complete_coverage
from paintnet.plan.keepout import KeepOut, load_keepout
from paintnet.plan.pipeline import PlanConfig, PlanResult, plan_part
from paintnet.plan.refine import RefineConfig, refine_program
from paintnet.plan.report import write_plan

__all__ = [
    "CompleteConfig",
    "KeepOut",
    "PlanConfig",
    "PlanResult",
    "RefineConfig",
    "complete_coverage",
    "load_keepout",
    "plan_part",
    "refine_program",
    "write_plan",
]
