"""How a training run starts: named presets and flat overrides of :class:`TrainConfig`.

:class:`TrainConfig` itself (what a run is, saved as plain JSON with it) lives in
:mod:`paintnet.model.run_config`, below the trainer and the predictor that both read it; it is
re-exported here. Runs start from a named preset (:data:`PRESETS`, each a :class:`TrainConfig`)
and any value can be overridden by name (:func:`build_config`); the network's output size (K*)
is derived from the trajectory size, λ and overlap so that the two never disagree.
"""

from __future__ import annotations

from dataclasses import fields, replace
from typing import Any

from paintnet.data.dataset import PreprocessConfig
from paintnet.data.segments import k_star
from paintnet.errors import InputError
from paintnet.model.config import EncoderConfig, ModelConfig
from paintnet.model.run_config import TrainConfig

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
