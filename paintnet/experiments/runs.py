"""Run specifications shared by the studies, with stable keys so that runs are reused and resumed.

Two studies that need the same training (the λ = 4 cuboids model of Table III and of the
concatenation study) build equal :class:`RunSpec` objects and therefore get the same run folder
``OUT/runs/<key>``: it is trained once. A run whose folder holds ``done.json`` is skipped when
an experiment is rerun, so an interrupted experiment continues where it stopped.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, replace
from typing import Any

from paintnet.data.segments import k_star
from paintnet.errors import InputError


class StudyUnavailable(InputError):
    """A study cannot run on this data (a category it needs is missing); ``all`` skips it."""


@dataclass(frozen=True)
class RunSpec:
    """One training run, in the paper's terms; the budget fills in sizes and schedules."""

    categories: tuple[str, ...]
    """Paper category names the model is trained on (one, or several for joint training)."""
    kind: str = "segments"
    """``segments`` (ours, λ = 1 is the point-wise baseline) or ``multipath``."""
    lambda_points: int = 4
    overlap: int = 1
    attraction: bool = True
    """Whether the b2e attraction term (weight 0.5) is in the loss."""
    traj_points: int = 2000
    num_segments: int | None = None
    """Predicted segments K; ``None`` = the paper's K* for ``traj_points``."""
    epochs: int = 1200
    train_fraction: float = 1.0
    subset_seed: int = 0
    """Seed of the random training subset when ``train_fraction < 1``."""
    init_from: RunSpec | None = None
    """Fine-tune from this run's final weights (few-shot and convergence studies)."""
    seed: int = 0

    def identity(self) -> dict[str, Any]:
        d = asdict(self)
        d["categories"] = list(self.categories)
        d["init_from"] = self.init_from.key() if self.init_from is not None else None
        return d

    def key(self) -> str:
        """A readable summary plus a hash of every field: equal specs give equal keys."""
        digest = hashlib.sha256(json.dumps(self.identity(), sort_keys=True).encode()).hexdigest()
        name = "+".join(self.categories)
        if self.kind == "multipath":
            name += "-multipath"
        else:
            name += f"-l{self.lambda_points}o{self.overlap}" + ("a" if self.attraction else "")
        name += f"-e{self.epochs}"
        if self.train_fraction < 1:
            name += f"-f{self.train_fraction:g}r{self.subset_seed}"
        if self.init_from is not None:
            name += "-ft"
        return f"{name}-s{self.seed}-{digest[:8]}"

    def with_(self, **changes: Any) -> RunSpec:
        return replace(self, **changes)


def pred_poses_for(spec: RunSpec) -> int | None:
    """The predicted-pose budget whose K* equals ``spec.num_segments`` (``None``: the default)."""
    if spec.num_segments is None or spec.kind != "segments":
        return None
    lam, ov, k = spec.lambda_points, spec.overlap, spec.num_segments
    poses = (k - 1) * (lam - ov) + lam if ov > 0 else k * lam
    assert k_star(poses, lam, ov) == k
    return poses
