"""``paintnet train``: train a PaintNet segment predictor (or a baseline) on a dataset root."""

from __future__ import annotations

import argparse
import json
import os

HELP = "train the PaintNet segment predictor (or a baseline) from a preset"

DATA_FLAGS = (
    "pc_points",
    "n_dense",
    "traj_points",
    "traj_sampling",
    "equal_spacing",
    "lambda_points",
    "overlap",
    "normalization",
    "sample_dt_s",
)
"""The :class:`~paintnet.data.dataset.PreprocessConfig` fields a run's flags may override."""
MODEL_FLAGS = ("kind", "num_strokes", "stroke_points", "num_paths", "dropout")
"""The :class:`~paintnet.model.config.ModelConfig` fields a run's flags may override."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    from paintnet.cli.fields import add_config_arguments
    from paintnet.cli.options import positive_int
    from paintnet.data.dataset import PreprocessConfig
    from paintnet.model.config import ENCODER_PRESETS, ModelConfig
    from paintnet.train.config import PRESETS, TrainConfig

    p.add_argument(
        "--data", help="dataset root (default $PAINTNET_ROOT; on --resume, the run's own)"
    )
    p.add_argument("--category", help="category folder(s), comma separated for joint training")
    p.add_argument("--preset", default="quick", choices=sorted(PRESETS), help="starting values")
    p.add_argument("--out", help="run folder to create")
    p.add_argument("--resume", metavar="RUN", help="continue the run in RUN from its last.pt")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--print-config", action="store_true", help="print the resolved config and exit")
    g = p.add_argument_group("overrides (generated from the run's config; default: the preset's)")
    keys = add_config_arguments(g, TrainConfig)
    keys += add_config_arguments(g, PreprocessConfig, DATA_FLAGS)
    keys += add_config_arguments(g, ModelConfig, MODEL_FLAGS)
    g.add_argument("--encoder", choices=sorted(ENCODER_PRESETS), help="encoder preset")
    g.add_argument(
        "--pred-poses",
        type=positive_int,
        help="predicted pose budget fixing K* (default traj points)",
    )
    p.set_defaults(override_keys=(*keys, "encoder", "pred_poses"))


def run(args: argparse.Namespace) -> int:
    from paintnet.cli.fields import given_values
    from paintnet.errors import InputError
    from paintnet.io.layout import parse_categories, resolve_root
    from paintnet.train.config import build_config
    from paintnet.train.loop import resume, train

    if args.resume:
        root = resolve_root(args.data) if args.data or os.environ.get("PAINTNET_ROOT") else None
        summary = resume(args.resume, args.epochs, data_root=root, progress=not args.no_progress)
        print(json.dumps(summary, indent=2))
        return 0
    overrides = given_values(args, args.override_keys)
    if args.category:
        overrides["categories"] = tuple(parse_categories(args.category))
    cfg = build_config(args.preset, **overrides)
    if args.print_config:
        print(json.dumps(cfg.to_dict(), indent=2))
        return 0
    if not args.out:
        raise InputError("--out RUN is required (or --resume RUN)")
    summary = train(cfg, resolve_root(args.data), args.out, progress=not args.no_progress)
    print(json.dumps(summary, indent=2))
    return 0
