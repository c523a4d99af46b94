"""Model configuration: frozen dataclasses saved as plain JSON with every run.

The paper's network (§IV-B; [PaintNet-code] in docs/REFERENCES.md) is the default: a PointNet++ SSG
encoder (SA 512 centres / r 0.2 / 32 neighbours / [64, 64, 128]; 128 / 0.4 / 64 / [128, 128, 256];
group-all [256, 512, 1024]) and a head MLP (1024, 1024, dropout 0.3) to K*·λ·6 numbers. Smaller
encoder presets exist for CPU training (``small``) and tests (``tiny``); radii are in normalised
units (the part fits the unit ball).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

from paintnet.config_keys import JsonConfig, setting
from paintnet.conventions import LAMBDA_POINTS, OVERLAP, WEIGHT_ORIENT
from paintnet.data.segments import k_star
from paintnet.errors import InputError

KINDS = ("segments", "multipath", "masks")
OPS_BACKENDS = ("auto", "numba", "torch")


@dataclass(frozen=True)
class SALevel:
    """One set-abstraction level: FPS to ``npoint`` centres, ball of ``radius``, ``nsample`` points."""

    npoint: int
    radius: float
    nsample: int
    mlp: tuple[int, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "mlp", tuple(int(w) for w in self.mlp))
        if self.npoint < 1 or self.nsample < 1 or self.radius <= 0 or not self.mlp:
            raise InputError(f"invalid set-abstraction level {self}")


@dataclass(frozen=True)
class EncoderConfig:
    """PointNet++ SSG encoder: sampled levels, then a group-all level with ``global_mlp``."""

    levels: tuple[SALevel, ...] = (
        SALevel(512, 0.2, 32, (64, 64, 128)),
        SALevel(128, 0.4, 64, (128, 128, 256)),
    )
    global_mlp: tuple[int, ...] = (256, 512, 1024)

    def __post_init__(self) -> None:
        levels = tuple(lv if isinstance(lv, SALevel) else SALevel(**lv) for lv in self.levels)
        object.__setattr__(self, "levels", levels)
        object.__setattr__(self, "global_mlp", tuple(int(w) for w in self.global_mlp))
        if not self.global_mlp:
            raise InputError("encoder global_mlp must not be empty")
        for a, b in zip(levels, levels[1:]):
            if b.npoint > a.npoint:
                raise InputError(f"SA level npoint must not grow: {a.npoint} then {b.npoint}")

    @property
    def out_dim(self) -> int:
        """Size of the global feature."""
        return self.global_mlp[-1]

    @property
    def min_points(self) -> int:
        """Fewest input points the encoder accepts (FPS cannot pick more centres than points)."""
        return self.levels[0].npoint if self.levels else 1

    @classmethod
    def preset(cls, name: str) -> EncoderConfig:
        """``paper`` (reference sizes), ``small`` (CPU 'quick' training), ``tiny`` (tests)."""
        try:
            return ENCODER_PRESETS[name]
        except KeyError:
            raise InputError(
                f"unknown encoder preset {name!r}; choose from {sorted(ENCODER_PRESETS)}"
            ) from None


ENCODER_PRESETS: dict[str, EncoderConfig] = {
    "paper": EncoderConfig(),
    "small": EncoderConfig(
        levels=(SALevel(256, 0.2, 16, (32, 32, 64)), SALevel(64, 0.4, 32, (64, 64, 128))),
        global_mlp=(128, 256, 512),
    ),
    "tiny": EncoderConfig(
        levels=(SALevel(64, 0.25, 16, (16, 16, 32)), SALevel(16, 0.5, 16, (32, 32, 64))),
        global_mlp=(64, 128, 256),
    ),
}


@dataclass(frozen=True)
class ModelConfig(JsonConfig):
    """Everything that fixes the network's shape and behaviour.

    ``kind="segments"`` predicts ``num_segments`` (K*) segments of ``lambda_points`` poses
    (λ = 1 is the point-wise baseline); ``kind="multipath"`` predicts ``num_strokes`` strokes of
    ``stroke_points`` poses (the multi-path regression baseline); ``kind="masks"`` predicts K*
    segments plus, for each, logits over ``num_paths`` path queries (:mod:`paintnet.model.masks`).
    """

    CONFIG_NAME = "model config"

    kind: str = setting(
        "segments",
        "segments (PaintNet), multipath (multi-path regression baseline) or masks (path masks)",
        choices=KINDS,
    )
    num_segments: int = 666
    lambda_points: int = LAMBDA_POINTS
    num_strokes: int = setting(8, "multipath: strokes predicted", low=1)
    stroke_points: int = setting(64, "multipath: poses per stroke", low=1)
    hidden: tuple[int, ...] = (1024, 1024)
    dropout: float = setting(0.3, "head dropout", low=0, high=1, high_open=True)
    weight_orient: float = WEIGHT_ORIENT
    encoder: EncoderConfig = field(default_factory=EncoderConfig)
    ops_backend: str = "auto"
    fps_start: int = 0
    direction_eps: float = 1e-6
    """Guard of the direction normalisation: ``v / sqrt(|v|² + eps²)`` (bounded gradient at 0)."""
    num_paths: int = setting(8, low=1)
    """``kind="masks"``: path queries Q, the most strokes a part can get (cuboids have 6)."""
    mask_hidden: int = 128
    """``kind="masks"``: width of the path-mask head's MLPs."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "hidden", tuple(int(h) for h in self.hidden))
        if isinstance(self.encoder, dict):
            object.__setattr__(self, "encoder", EncoderConfig(**self.encoder))
        if self.kind not in KINDS:
            raise InputError(f"model kind must be one of {KINDS}, got {self.kind!r}")
        if self.ops_backend not in OPS_BACKENDS:
            raise InputError(f"ops_backend must be one of {OPS_BACKENDS}, got {self.ops_backend!r}")
        k, lam = self.output_shape
        if k < 1 or lam < 1:
            raise InputError(f"model output shape must be positive, got {k} x {lam}")
        if not 0.0 <= self.dropout < 1.0:
            raise InputError(f"dropout must be in [0, 1), got {self.dropout}")
        if self.weight_orient <= 0:
            raise InputError(f"weight_orient must be > 0, got {self.weight_orient}")
        if self.num_paths < 1 or self.mask_hidden < 1:
            raise InputError(
                f"num_paths and mask_hidden must be >= 1, got {self.num_paths}, {self.mask_hidden}"
            )

    @property
    def output_shape(self) -> tuple[int, int]:
        """``(items, poses per item)``: ``(K*, λ)`` or ``(num_strokes, stroke_points)``."""
        if self.kind in ("segments", "masks"):
            return self.num_segments, self.lambda_points
        return self.num_strokes, self.stroke_points

    @classmethod
    def for_segments(
        cls,
        traj_points: int,
        lambda_points: int = LAMBDA_POINTS,
        overlap: int = OVERLAP,
        **kwargs: Any,
    ) -> ModelConfig:
        """Config with the paper's K* for ``traj_points`` predicted poses (666 for 2000, λ 4, o 1)."""
        return cls(
            kind="segments",
            num_segments=k_star(traj_points, lambda_points, overlap),
            lambda_points=lambda_points,
            **kwargs,
        )

    def with_encoder(self, preset: str) -> ModelConfig:
        """A copy using a named encoder preset."""
        return replace(self, encoder=EncoderConfig.preset(preset))
