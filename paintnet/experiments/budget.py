"""Experiment budgets: how many parts, epochs, points and repetitions each study may use.

One frozen dataclass fixes everything that scales an experiment, so the same study code runs as a
seconds-long smoke test (``tiny``), as a CPU reproduction that finishes all six studies in about
half an hour on 2 cores (``cpu``), and at the paper's scale on a GPU (``paper``: 1200 epochs,
5120 input points, the paper's L per category, 12 repetitions, the full splits). Its training
part is a training preset with overrides (:attr:`Budget.train`, a
:class:`~paintnet.train.config.TrainConfig`), the shape the demo's budgets have too. The budget
is saved with every result so that a table always says what it was computed with.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from typing import Any

from paintnet.config_keys import JsonConfig, config_to_dict
from paintnet.conventions import CATEGORIES
from paintnet.errors import InputError
from paintnet.model.config import ENCODER_PRESETS
from paintnet.train.config import TrainConfig, build_config

PAPER_TRAJ_POINTS: dict[str, int] = {
    "cuboids": 2000,
    "windows": 500,
    "shelves": 4000,
    "containers": 1000,
}
"""The paper's L (time-uniform poses kept per program) per category (§V-A)."""

PAPER_JOINT_TRAJ_POINTS = 2000
"""L of the joint-training and generalisation studies (§V-E)."""


@dataclass(frozen=True)
class Budget(JsonConfig):
    """Everything that makes an experiment cheaper or dearer; nothing that changes its meaning."""

    CONFIG_NAME = "budget"

    name: str
    train: TrainConfig
    """What every run starts from: a training preset with the budget's model, input points,
    optimiser, epochs of a full run, precision and torch threads. Each run sets its own
    categories, poses, λ, schedule and seed on top (:meth:`Experiment.train_config
    <paintnet.experiments.runner.Experiment.train_config>`)."""
    traj_points: dict[str, int] = field(default_factory=lambda: dict(PAPER_TRAJ_POINTS))
    joint_traj_points: int = PAPER_JOINT_TRAJ_POINTS
    max_train: int | None = None
    """Train parts used per category (first N of the split); ``None`` = the whole split."""
    max_test: int | None = None
    """Test parts evaluated per category; ``None`` = the whole split."""
    generate_train: int | None = None
    """Train parts per category when the synthetic data set is generated for the study;
    ``None`` = the real PaintNet's counts (300 / 145 / 312 / 88 samples, split 80/20)."""
    generate_test: int = 4
    repetitions: int = 12
    """Repetitions (seeds) of the few-shot and convergence studies (the paper's 12)."""
    few_shot_fractions: tuple[float, ...] = (0.05, 0.1, 0.25, 0.5)
    convergence_fractions: tuple[float, ...] = (0.5, 1.0)
    convergence_factor: float = 0.1
    """Epoch share of the short schedule (the paper's 120 of 1200 epochs)."""
    few_shot_epoch_factors: tuple[float, ...] = (0.5, 1.0)
    """Epoch shares at which few-shot runs are reported (the paper's 600 and 1200)."""
    lambda_grid: tuple[tuple[int, int], ...] = (
        (1, 0),
        (2, 0),
        (4, 0),
        (6, 0),
        (8, 0),
        (10, 0),
        (2, 1),
        (4, 1),
        (6, 1),
        (8, 1),
        (10, 1),
        (4, 2),
        (6, 2),
        (8, 2),
        (10, 2),
    )
    """(λ, overlap) pairs of the sensitivity study."""
    lambda_category: str = "cuboids"
    taus: tuple[float, ...] = (0.02, 0.05, 0.1, 0.15, 0.25, 0.5, 1.0)
    pose_plots: int = 4
    """Categories that get a qualitative pose plot in the segments study (3-D plots are slow)."""
    concat_ablation: bool = True
    """Also train attraction-only and overlap-only models in the concatenation study."""
    multipath_strokes: int = 6
    """Strokes of the multi-path regression baseline (the paper's 6 × 333 on cuboids)."""
    sim_max_edge_mm: float | None = None
    """Evaluation-surface edge of the simulator (``None``: its default, 20 mm)."""
    sim_step_mm: float | None = None
    """Arc-length integration step of the simulator (``None``: its default, 10 mm). PC is
    relative to the expert simulated the same way; 40 mm / 20 mm moved PC by < 1 point on
    cuboids and halved the simulation time."""
    seed: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "traj_points", {str(k): int(v) for k, v in self.traj_points.items()}
        )
        object.__setattr__(
            self, "lambda_grid", tuple((int(a), int(b)) for a, b in self.lambda_grid)
        )
        for name in (
            "few_shot_fractions",
            "convergence_fractions",
            "taus",
            "few_shot_epoch_factors",
        ):
            object.__setattr__(self, name, tuple(float(v) for v in getattr(self, name)))
        if self.repetitions < 1:
            raise InputError(f"budget {self.name!r}: repetitions must be >= 1")
        for lam, ov in self.lambda_grid:
            if not 0 <= ov < lam:
                raise InputError(f"budget {self.name!r}: overlap {ov} must be in [0, λ={lam})")

    @property
    def epochs(self) -> int:
        """Training epochs of a full run (the paper's 1200)."""
        return self.train.epochs

    def traj_points_for(self, category: str) -> int:
        """L of one category (unknown, e.g. real ``cuboids-v1``, falls back to its base name)."""
        base = category.split("-")[0]
        return int(
            self.traj_points.get(category, self.traj_points.get(base, self.joint_traj_points))
        )

    def spray_params(self):
        """The simulator parameters of this budget (:class:`paintnet.sim.SprayParams`)."""
        from paintnet.sim import SprayParams

        kw = {}
        if self.sim_max_edge_mm is not None:
            kw["max_edge_mm"] = float(self.sim_max_edge_mm)
        if self.sim_step_mm is not None:
            kw["step_mm"] = float(self.sim_step_mm)
        return SprayParams(**kw)

    def fingerprint(self) -> str:
        """Hash of the fields that change what a run learns or how it is scored.

        Study-level lists (repetitions, fractions, λ grid, τ values) are left out, so growing a
        study reuses the runs already trained; epochs are part of each run's own key.
        """
        import hashlib
        import json

        study_level = {
            "name",
            "train",
            "repetitions",
            "few_shot_fractions",
            "convergence_fractions",
            "convergence_factor",
            "few_shot_epoch_factors",
            "lambda_grid",
            "lambda_category",
            "taus",
            "concat_ablation",
            "multipath_strokes",
            "generate_train",
            "generate_test",
            "pose_plots",
        }
        d = {k: v for k, v in self.to_dict().items() if k not in study_level}
        d.update(_fingerprinted_training(self.train))
        for k, neutral in _NEUTRAL_LATER_FIELDS.items():  # keeps older run folders valid
            if d.get(k) == neutral:
                d.pop(k)
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:8]

    def short_epochs(self) -> int:
        return max(1, round(self.epochs * self.convergence_factor))


_NEUTRAL_LATER_FIELDS: dict[str, Any] = {"head_init": "default"}
"""Fields added after runs were recorded: at this value they leave the fingerprint unchanged."""


def _fingerprinted_training(t: TrainConfig) -> dict[str, Any]:
    """The training values in a budget's fingerprint, under the names they had as budget fields
    (before a budget held a :class:`TrainConfig`), so that the run folders recorded then stay
    valid. The rest of a run's training config comes from its preset, as it did then."""
    encoder = next((k for k, v in ENCODER_PRESETS.items() if v == t.model.encoder), None)
    return {
        "batch_size": t.batch_size,
        "lr": t.lr,
        "pc_points": t.data.pc_points,
        "encoder": encoder if encoder is not None else config_to_dict(t.model.encoder),
        "hidden": list(t.model.hidden),
        "dropout": t.model.dropout,
        "head_init": t.head_init,
        "precision": t.precision,
    }


_SMALL_LAMBDA_GRID = ((2, 0), (4, 0), (8, 0), (2, 1), (4, 1), (8, 1))


def _cpu_budget(
    name: str, parts: int, test_parts: int, poses: int, training: dict[str, Any], **study: Any
) -> Budget:
    """A budget for the CPU: ``parts`` train and ``test_parts`` test parts per category
    generated and used, ``poses`` per program in every category, the ``quick`` preset made
    smaller (``training`` on top), one epoch share for few-shot, no concatenation ablation and
    a coarser simulator (40 mm surface, 20 mm step)."""
    return Budget(
        name=name,
        train=build_config(
            "quick",
            encoder="tiny",
            dropout=0.0,
            # on a loaded 2-core CPU the tiny model ran 35 % faster in fp32 than under bf16
            precision="fp32",
            # two threads contending with other jobs made a training step 20x slower than one
            num_threads=1,
            head_init="default",
            **training,
        ),
        traj_points=dict.fromkeys(CATEGORIES, poses),
        joint_traj_points=poses,
        max_train=parts,
        max_test=test_parts,
        generate_train=parts,
        generate_test=test_parts,
        few_shot_epoch_factors=(1.0,),
        concat_ablation=False,
        sim_max_edge_mm=40.0,
        sim_step_mm=20.0,
        **study,
    )


BUDGETS: dict[str, Budget] = {
    # The paper's values; the head starts as the paper's (``default``), as in docs/RESULTS.md.
    "paper": Budget(name="paper", train=build_config("paper-cuboids", n_dense=20480)),
    "cpu": _cpu_budget(
        "cpu",
        parts=60,
        test_parts=4,
        poses=600,
        training={
            "epochs": 60,
            "batch_size": 4,
            "lr": 3e-3,
            "pc_points": 1024,
            "n_dense": 4096,
            "hidden": (256, 256),
        },
        repetitions=2,
        few_shot_fractions=(0.05, 0.1, 0.25, 0.5),
        convergence_fractions=(0.5, 1.0),
        lambda_grid=_SMALL_LAMBDA_GRID,
        taus=(0.02, 0.05, 0.15, 0.5),
    ),
    "tiny": _cpu_budget(
        "tiny",
        parts=4,
        test_parts=2,
        poses=96,
        training={
            "epochs": 1,
            "batch_size": 4,
            "lr": 1e-3,
            "pc_points": 256,
            "n_dense": 2048,
            "hidden": (32,),
        },
        repetitions=1,
        few_shot_fractions=(0.5,),
        convergence_fractions=(1.0,),
        lambda_grid=((2, 0), (4, 1)),
        taus=(0.15,),
        multipath_strokes=2,
        pose_plots=1,
    ),
}


def get_budget(name: str, **overrides: Any) -> Budget:
    """A named budget, optionally with fields replaced (``repetitions=2``); a training value
    (``epochs=5``, ``head_init="template"``) replaces that value of :attr:`Budget.train`."""
    try:
        b = BUDGETS[name]
    except KeyError:
        raise InputError(f"unknown budget {name!r}; choose from {sorted(BUDGETS)}") from None
    overrides = {k: v for k, v in overrides.items() if v is not None}
    own = {f.name for f in fields(Budget)}
    training = {k: overrides.pop(k) for k in list(overrides) if k not in own}
    if training:
        overrides["train"] = build_config(b.train, **training)
    return replace(b, **overrides) if overrides else b
