"""The training run's configuration: one frozen dataclass, saved as plain JSON with every run.

:class:`TrainConfig` nests the data preprocessing (:class:`PreprocessConfig`) and the network
(:class:`ModelConfig`) and adds the optimiser, loss, schedule and bookkeeping fields. Runs start
from a named preset (:data:`PRESETS`, each a :class:`TrainConfig`) and any value can be
overridden by name (:func:`build_config`); the network's output size (K*) is derived from the
trajectory size, λ and overlap so that the two never disagree.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field, fields, replace
from typing import Any

from paintnet.config_keys import JsonConfig, setting
from paintnet.conventions import GUN_SPEED_MM_S
from paintnet.data.dataset import PreprocessConfig
from paintnet.data.segments import k_star
from paintnet.data.spray_time import PartTiming, part_timing
from paintnet.errors import InputError
from paintnet.model.config import EncoderConfig, ModelConfig
from paintnet.program import Timing

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TrainConfig(JsonConfig):
    """Everything that determines a training run (besides the data on disk)."""

    CONFIG_NAME = "training config"

    data: PreprocessConfig = field(default_factory=PreprocessConfig, metadata={"cli": False})
    model: ModelConfig = field(default_factory=ModelConfig, metadata={"cli": False})
    categories: tuple[str, ...] = field(default=("cuboids",), metadata={"cli": False})
    preset: str = setting("custom", cli=False)
    epochs: int = setting(1200, "training epochs", low=1)
    batch_size: int = setting(32, "global batch size (split across torchrun processes)", low=1)
    lr: float = setting(1e-3, "Adam learning rate", low=0, low_open=True)
    weight_decay: float = setting(0.0, "Adam weight decay", low=0)
    lr_step_size: int = setting(400, low=1)
    """StepLR period in epochs (the configs' ``steplr``); the LR is multiplied by ``lr_gamma``."""
    lr_gamma: float = setting(0.5, "StepLR factor", low=0, low_open=True)
    alpha: float = setting(0.5, low=0)
    """Weight of the attraction loss L_b2e (paper's α)."""
    legacy_start_velocity: bool = False
    """Reproduce the reference code's end-velocity bug in L_b2e (comparisons only)."""
    mask_weight: float = setting(1.0, low=0)
    """``kind="masks"``: weight of the path-mask BCE (:mod:`paintnet.losses.masks`)."""
    mask_conf_weight: float = setting(1.0, low=0)
    """``kind="masks"``: weight of the path-confidence BCE."""
    grad_clip: float = setting(0.0, low=0)
    """Clip the gradient norm to this (0: off; the paper does not clip)."""
    pose_weight: float = setting(0.0, low=0)
    """Weight β of the pose-wise Chamfer (what PCD measures) added to the segment losses
    (``kind="segments"`` only; 0: the paper's loss, :func:`paintnet.losses.paintnet_loss`)."""
    ema_decay: float = setting(0.0, low=0, high=1, high_open=True)
    """Validate, select and save ``best.pt`` with an exponential moving average of the weights
    at this decay per step (0: off, the live weights; :mod:`paintnet.train.ema`)."""
    val_fraction: float = setting(0.1, low=0, high=1, low_open=True, high_open=True)
    """Share of the *train* split held out for validation (at least one sample)."""
    train_fraction: float = setting(1.0, low=0, high=1, low_open=True)
    """Keep this share of the remaining train samples (seeded shuffle + truncation; few-shot)."""
    select_on: str = setting("val_pcd", choices=("val_pcd", "val_loss"))
    """Validation metric that picks ``best.pt``: ``val_pcd`` or ``val_loss``."""
    eval_every: int = setting(10, low=1)
    """Validate and write ``last.pt`` every this many epochs (and at the last epoch)."""
    seed: int = setting(42, "seed of the run (init, split, order, point sampling)", low=0)
    device: str = setting("auto", "auto, cpu, cuda or cuda:N")
    precision: str = setting("auto", "auto, fp32 or bf16 (autocast)")
    compile: str = setting("auto", choices=("auto", "on", "off"))
    """``torch.compile`` the network's training steps: ``on``, ``off`` or ``auto`` (off for now:
    compiled and eager outputs are not yet shown equal; :func:`paintnet.runtime.resolve_compile`)."""
    dataset_scale_mm: float | None = setting(None, low=0, low_open=True)
    """Per-dataset scale; ``None`` computes it from the train split(s) when the run starts."""
    seconds_per_pose: float | None = setting(None, cli=False)
    """Mean spray seconds per resampled pose of the train split(s), filled when the run starts:
    predictions are executed per-pose at this value (:meth:`program_timing`). Runs saved
    before it existed have None and fall back to constant speed."""
    spray_s_per_mm2: float | None = setting(None, cli=False)
    """With ``spray_area_exponent`` p, the train split's expert spray time T as a function of
    part area A, fitted when the run starts: ``T = spray_s_per_mm2 · A₀ · (A / A₀)^p`` (A₀ = 1
    m²), which a predicted program on a part of area A sprays (:meth:`part_timing`,
    :mod:`paintnet.data.spray_time`). Runs saved before it existed have None and keep
    :meth:`program_timing`'s fixed time per pose."""
    spray_area_exponent: float | None = setting(None, cli=False)
    """p above; None (runs saved before it existed): 1, spray time proportional to the area."""
    init_from: str | None = None
    """Run directory (or checkpoint) whose weights initialise this run (fine-tuning)."""
    encoder_init: str | None = None
    """Optional ModelNet PointNet++ SSG checkpoint for the encoder."""
    head_init: str = setting("default", choices=("default", "template"))
    """``default`` (the paper) or ``template``: output layer starts from the medoid training
    program (:mod:`paintnet.train.template`); ignored when fine-tuning (``init_from``)."""
    num_threads: int = setting(0, low=0)
    """torch intra-op threads (0: torch's default)."""
    time_budget_min: float | None = setting(None, low=0, low_open=True)
    """Wall-clock budget of the whole run in minutes (data loading included); when set, the
    LR follows a cosine over the budget and the run stops cleanly after the last epoch that
    fits, ``epochs`` being an upper bound (:mod:`paintnet.train.budget`)."""
    data_workers: int = setting(2, low=1)
    """Processes preprocessing the samples missing from the cache when a run starts."""
    aug_rotate_deg: float = setting(0.0, low=0)
    """Augmentation: rotate each training sample about the vertical (z) axis by an angle
    uniform in ±this (180: any angle); cloud, poses and segments together
    (:mod:`paintnet.train.augment`)."""
    aug_mirror: bool = False
    """Augmentation: mirror half of the training samples (x → −x), reversing every segment's
    pose order so that strokes keep the expert's handedness."""
    aug_scale: float = setting(0.0, low=0)
    """Augmentation: scale positions by a factor uniform in 1 ± this (directions unchanged)."""

    def __post_init__(self) -> None:
        if isinstance(self.data, dict):
            object.__setattr__(self, "data", PreprocessConfig.from_dict(self.data))
        if isinstance(self.model, dict):
            object.__setattr__(self, "model", ModelConfig.from_dict(self.model))
        object.__setattr__(self, "categories", tuple(self.categories))
        if not self.categories:
            raise InputError("at least one category is needed")
        if self.time_budget_min is not None and not self.time_budget_min > 0:
            raise InputError(f"time_budget_min must be > 0, got {self.time_budget_min}")
        if not 0.0 <= self.aug_scale < 0.5 or not 0.0 <= self.aug_rotate_deg <= 180.0:
            raise InputError("aug_scale must be in [0, 0.5) and aug_rotate_deg in [0, 180]")
        for name in ("epochs", "batch_size", "lr_step_size", "eval_every"):
            if int(getattr(self, name)) < 1:
                raise InputError(f"{name} must be >= 1, got {getattr(self, name)}")
        if not self.lr > 0:
            raise InputError(f"lr must be > 0, got {self.lr}")
        if self.seconds_per_pose is not None and not self.seconds_per_pose > 0:
            raise InputError(f"seconds_per_pose must be > 0, got {self.seconds_per_pose}")
        if self.spray_s_per_mm2 is not None and not self.spray_s_per_mm2 > 0:
            raise InputError(f"spray_s_per_mm2 must be > 0, got {self.spray_s_per_mm2}")
        if self.spray_area_exponent is not None and not math.isfinite(self.spray_area_exponent):
            raise InputError(f"spray_area_exponent must be finite, got {self.spray_area_exponent}")
        if not 0.0 < self.val_fraction < 1.0:
            raise InputError(f"val_fraction must be in (0, 1), got {self.val_fraction}")
        if not 0.0 < self.train_fraction <= 1.0:
            raise InputError(f"train_fraction must be in (0, 1], got {self.train_fraction}")
        if not 0.0 <= self.ema_decay < 1.0 or self.pose_weight < 0:
            raise InputError(
                f"ema_decay must be in [0, 1) and pose_weight >= 0, got {self.ema_decay}, "
                f"{self.pose_weight}"
            )
        if self.pose_weight > 0 and self.model.kind != "segments":
            raise InputError("pose_weight > 0 needs a segment model (kind=segments)")
        if self.head_init not in ("default", "template"):
            raise InputError(f"head_init must be default or template, got {self.head_init!r}")
        if self.head_init == "template" and self.model.kind not in ("segments", "masks"):
            raise InputError("head_init=template needs a segment model (kind=segments or masks)")
        if self.compile not in ("auto", "on", "off"):
            raise InputError(f"compile must be auto, on or off, got {self.compile!r}")
        if self.select_on not in ("val_pcd", "val_loss"):
            raise InputError(f"select_on must be val_pcd or val_loss, got {self.select_on!r}")
        if (
            self.model.kind in ("segments", "masks")
            and self.model.lambda_points != self.data.lambda_points
        ):
            raise InputError(
                f"model λ={self.model.lambda_points} differs from data λ={self.data.lambda_points}"
            )
        if self.data.pc_points < self.model.encoder.min_points:
            raise InputError(
                f"pc_points={self.data.pc_points} is below the encoder's first FPS level "
                f"({self.model.encoder.min_points})"
            )

    @property
    def output_intervals(self) -> int:
        """Gun-on pose intervals of one model output (K*·(λ−1) for segments; poses − 1 when
        λ = 1, the joined chain): the intervals that share a part's spray time."""
        items, per_item = self.model.output_shape
        return items * (per_item - 1) if per_item > 1 else items - 1

    def part_timing(self, area_mm2: float | None) -> PartTiming:
        """How this run's predicted program on a part of ``area_mm2`` (mm²; None: unknown, e.g.
        a point cloud) is executed: per-pose at ``T(area) / output_intervals`` seconds (T: the
        train split's expert spray time fitted against area), so it sprays as long as the
        train split's experts spray on a part of that size; else the
        fixed rule of :meth:`program_timing` (its ``fallback`` says why). The one timing path of
        predict, evaluate and the demo."""
        return part_timing(
            self.spray_s_per_mm2,
            self.spray_area_exponent,
            self.seconds_per_pose,
            area_mm2,
            self.output_intervals,
            GUN_SPEED_MM_S,
        )

    def program_timing(self) -> Timing:
        """The part-independent rule (runs without ``spray_s_per_mm2``, parts of unknown area):
        per-pose at the train split's mean seconds per resampled pose (each pose stands for the
        same share of the expert's time), or, for runs that predate it, constant speed (logged).
        Programs on a known part take :meth:`part_timing`."""
        if self.seconds_per_pose is not None:
            return Timing.per_pose(self.seconds_per_pose)
        log.info(
            "this run stores no seconds_per_pose (trained before runs recorded it): its "
            "programs run at constant speed %.0f mm/s",
            GUN_SPEED_MM_S,
        )
        return Timing.constant_speed(GUN_SPEED_MM_S)


# Flat override names understood by build_config (CLI flags map onto these 1:1).
DATA_KEYS = tuple(f.name for f in fields(PreprocessConfig))
MODEL_KEYS = (
    "kind",
    "encoder",
    "hidden",
    "dropout",
    "num_strokes",
    "stroke_points",
    "ops_backend",
    "num_paths",
    "mask_hidden",
)
DERIVED_KEYS = ("pred_poses",)
TRAIN_KEYS = tuple(f.name for f in fields(TrainConfig) if f.name not in ("data", "model"))
_CARRIED_MODEL_KEYS = ("hidden", "dropout", "ops_backend", "num_paths", "mask_hidden")
"""Model fields an override replaces and a preset otherwise passes on unchanged."""
MULTIPATH_STROKES = 6
"""Strokes of a multipath model when neither the preset nor an override says (the paper's 6)."""


def build_config(preset: str | TrainConfig = "quick", /, **overrides: Any) -> TrainConfig:
    """A :class:`TrainConfig` from ``preset`` (a name in :data:`PRESETS` or a config) with flat
    ``overrides`` (``None`` values ignored).

    Keys are :class:`PreprocessConfig` fields (``pc_points``, ``traj_points``, ``lambda_points``,
    ``overlap``, ...), model keys (``kind``, ``encoder`` preset name, ``hidden``, ``dropout``,
    ``num_strokes``, ``stroke_points``), ``pred_poses`` (predicted pose budget, default
    ``traj_points``) and :class:`TrainConfig` fields (``epochs``, ``batch_size``, ``lr``, ...).
    The derived values are never taken from the preset but derived again from the result: K*
    (from the pose budget, λ and overlap), a multipath model's ``stroke_points`` (pose budget /
    strokes), the model's λ and orientation weight (the data's) and the data seed (``seed``
    seeds both training and the data sampling). When λ is overridden to a value not above the
    preset's overlap and ``overlap`` is not given, overlap becomes 0 (λ = 1 has none).
    """
    base = preset if isinstance(preset, TrainConfig) else get_preset(preset)
    given = {k: v for k, v in overrides.items() if v is not None}
    allowed = set(DATA_KEYS) | set(MODEL_KEYS) | set(DERIVED_KEYS) | set(TRAIN_KEYS)
    unknown = sorted(set(given) - allowed)
    if unknown:
        raise InputError(f"unknown config overrides: {unknown}")
    if (
        "lambda_points" in given
        and "overlap" not in given
        and base.data.overlap >= given["lambda_points"]
    ):
        given["overlap"] = 0
    if not isinstance(preset, TrainConfig):
        given["preset"] = preset
    train_kwargs = {k: given[k] for k in TRAIN_KEYS if k in given}
    if isinstance(train_kwargs.get("categories"), str):
        train_kwargs["categories"] = tuple(
            c.strip() for c in train_kwargs["categories"].split(",") if c.strip()
        )
    try:
        data = replace(
            base.data,
            **{k: given[k] for k in DATA_KEYS if k in given and k != "seed"},
            seed=int(given.get("seed", base.seed)),
        )
        model = _model_config(data, base.model, given)
        return replace(base, data=data, model=model, **train_kwargs)
    except (TypeError, ValueError) as e:
        raise InputError(f"bad training config: {e}") from None


def _model_config(data: PreprocessConfig, base: ModelConfig, given: dict[str, Any]) -> ModelConfig:
    kind = given.get("kind", base.kind)
    pred_poses = int(given.get("pred_poses") or data.traj_points)
    kwargs: dict[str, Any] = {
        "kind": kind,
        "weight_orient": data.weight_orient,
        "encoder": EncoderConfig.preset(given["encoder"]) if "encoder" in given else base.encoder,
        "lambda_points": data.lambda_points,
    }
    for k in _CARRIED_MODEL_KEYS:
        kwargs[k] = given.get(k, getattr(base, k))
    if kind in ("segments", "masks"):
        kwargs["num_segments"] = k_star(pred_poses, data.lambda_points, data.overlap)
    else:
        default = base.num_strokes if base.kind == "multipath" else MULTIPATH_STROKES
        strokes = int(given.get("num_strokes", default))
        kwargs["num_strokes"] = strokes
        kwargs["stroke_points"] = int(given.get("stroke_points") or max(2, pred_poses // strokes))
    return ModelConfig(**kwargs)


_PAPER = build_config(
    TrainConfig(),
    pc_points=5120,
    lambda_points=4,
    overlap=1,
    normalization="per-dataset",
    encoder="paper",
    epochs=1200,
    lr_step_size=400,
    batch_size=32,
    lr=1e-3,
    alpha=0.5,
    eval_every=10,
)
"""What the paper's per-category runs share (§VI-A; [PaintNet-code] in docs/REFERENCES.md). The
authors' configs say 1250 epochs, the paper 1200: we follow the paper, with the configs' StepLR
period of 400 epochs."""

_QUICK = build_config(
    TrainConfig(),
    pc_points=2048,
    traj_points=1000,
    lambda_points=4,
    overlap=1,
    normalization="per-dataset",
    encoder="small",
    hidden=(512, 512),
    batch_size=8,
    lr=2e-3,
    alpha=0.5,
    head_init="template",
    precision="fp32",
)
"""The model and data of the CPU presets ``quick`` and ``cpu``."""

PRESETS: dict[str, TrainConfig] = {
    name: build_config(base, preset=name, **values)
    for name, base, values in (
        ("paper-cuboids", _PAPER, {"categories": ("cuboids",), "traj_points": 2000}),
        ("paper-windows", _PAPER, {"categories": ("windows",), "traj_points": 500}),
        ("paper-shelves", _PAPER, {"categories": ("shelves",), "traj_points": 4000}),
        ("paper-containers", _PAPER, {"categories": ("containers",), "traj_points": 1000}),
        # A few minutes on 2 idle CPU cores (≈ 1.2 s per epoch on ~100 parts): the "small"
        # encoder, fewer points and poses, a template-initialised head, lr 2e-3 and fp32 (bf16
        # autocast is only ~20 % faster for this model and its train-mode BatchNorm gradients
        # are far from fp32's, docs/BENCHMARKS.md). On 120 synthetic cuboids the template head
        # halved the test PCD at 30 epochs (273 vs 467, docs/TRAINING.md).
        ("quick", _QUICK, {"epochs": 200, "lr_step_size": 60, "eval_every": 10}),
        # 30 minutes of wall clock on 2 CPU cores, on ~1000 generated parts (docs/TRAINING.md):
        # the quick model and data, trained against a time budget (cosine LR over the budget, as
        # many epochs as fit), validating every 2 epochs on 5 % of train. No dropout: on 1064
        # cuboids the model underfits (train loss above validation loss all run), and dropout
        # 0 instead of 0.3 took the best validation PCD from 81 to 60 in the same 30 minutes.
        (
            "cpu",
            _QUICK,
            {
                "epochs": 10000,
                "time_budget_min": 30.0,
                "eval_every": 2,
                "val_fraction": 0.05,
                "dropout": 0.0,
            },
        ),
        # For tests: a model of a few hundred thousand weights that trains in seconds.
        (
            "tiny",
            TrainConfig(),
            {
                "pc_points": 256,
                "n_dense": 1024,
                "traj_points": 120,
                "lambda_points": 4,
                "overlap": 1,
                "normalization": "per-dataset",
                "encoder": "tiny",
                "hidden": (64, 64),
                "dropout": 0.0,
                "epochs": 4,
                "lr_step_size": 2,
                "batch_size": 4,
                "eval_every": 1,
            },
        ),
    )
}
"""The named starting points of ``paintnet train --preset``: each a :class:`TrainConfig`, built
as overrides of a shared base so that its derived values (K*) follow its own pose budget."""


def get_preset(name: str) -> TrainConfig:
    """The preset ``name`` (an :class:`InputError` naming the choices when there is none)."""
    try:
        return PRESETS[name]
    except KeyError:
        raise InputError(f"unknown preset {name!r}; choose from {sorted(PRESETS)}") from None


def with_overrides(cfg: TrainConfig, **changes: Any) -> TrainConfig:
    """A copy with top-level :class:`TrainConfig` fields changed (``None`` values ignored)."""
    return replace(cfg, **{k: v for k, v in changes.items() if v is not None})


def config_summary(cfg: TrainConfig) -> str:
    """One line for logs: the run's shape."""
    k, per = cfg.model.output_shape
    return (
        f"{cfg.preset}: {','.join(cfg.categories)} kind={cfg.model.kind} K*={k} poses/item={per} "
        f"pc={cfg.data.pc_points} traj={cfg.data.traj_points} epochs={cfg.epochs} "
        f"batch={cfg.batch_size} lr={cfg.lr}"
    )


__all__ = [
    "PRESETS",
    "TrainConfig",
    "build_config",
    "config_summary",
    "get_preset",
    "with_overrides",
]
