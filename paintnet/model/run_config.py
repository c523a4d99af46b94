"""What a training run *is*: :class:`TrainConfig`, saved as plain JSON in every run and checkpoint.

It lives beside the network it builds because every reader of a run needs it — the loader
(:mod:`paintnet.model.runs`) to rebuild the network, predict for the run's normalisation and
timing, evaluation for its categories — and none of them should import the trainer. How runs
*start* (presets, flat overrides, derived sizes) stays in :mod:`paintnet.train.config`, which
re-exports :class:`TrainConfig`.

:class:`TrainConfig` nests the data preprocessing (:class:`PreprocessConfig`) and the network
(:class:`ModelConfig`) and adds the optimiser, loss, schedule and bookkeeping fields.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

from paintnet.config_keys import JsonConfig, setting
from paintnet.conventions import GUN_SPEED_MM_S
from paintnet.data.dataset import PreprocessConfig
from paintnet.data.spray_time import PartTiming, part_timing
from paintnet.errors import InputError
from paintnet.model.config import ModelConfig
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
    freeze_batchnorm: bool = False
    """Fine-tuning: BatchNorm's running statistics are recomputed on the train split when the
    run starts, then every training step uses them instead of its batch's statistics, so the
    steps optimise the network that validation and inference run (:mod:`paintnet.train.bn`)."""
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
