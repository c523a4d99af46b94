"""``paintnet train``: train a PaintNet segment predictor (or a baseline) on a dataset root."""

from __future__ import annotations

import argparse
import json
import os
from collections.abc import Callable
from typing import Any

from paintnet.cli import options

HELP = "train the PaintNet segment predictor (or a baseline) from a preset"

pos, non_neg = options.positive_float, options.non_negative_float
pos_int, non_neg_int = options.positive_int, options.non_negative_int
fraction_below_one, positive_fraction = options.fraction_below_one, options.positive_fraction
open_fraction = options.float_in(0, 1, low_open=True, high_open=True)

# (flag, config key, argparse type (a range of paintnet.cli.options for numbers), help)
_OVERRIDES: tuple[tuple[str, str, Callable[[str], Any], str], ...] = (
    ("--epochs", "epochs", pos_int, "training epochs"),
    ("--batch-size", "batch_size", pos_int, "global batch size (split across torchrun processes)"),
    ("--lr", "lr", pos, "Adam learning rate"),
    ("--lr-step-size", "lr_step_size", pos_int, "StepLR period in epochs (LR x0.5 each period)"),
    ("--lr-gamma", "lr_gamma", pos, "StepLR factor"),
    ("--weight-decay", "weight_decay", non_neg, "Adam weight decay"),
    ("--alpha", "alpha", non_neg, "weight of the attraction loss L_b2e"),
    ("--lambda-points", "lambda_points", pos_int, "poses per segment (1: point-wise baseline)"),
    ("--overlap", "overlap", non_neg_int, "poses shared by consecutive segments"),
    ("--traj-points", "traj_points", pos_int, "poses kept by time-uniform resampling"),
    ("--pred-poses", "pred_poses", pos_int, "predicted pose budget fixing K* (default traj points)"),
    ("--pc-points", "pc_points", pos_int, "points in the encoder's input cloud"),
    ("--n-dense", "n_dense", pos_int, "dense surface points the input cloud is drawn from"),
    ("--traj-sampling", "traj_sampling", str, "time-uniform (paper) or equal-spaced"),
    ("--equal-spacing", "equal_spacing", pos, "spacing of equal-spaced resampling (6-D units)"),
    ("--normalization", "normalization", str, "per-dataset (paper), per-mesh or none"),
    ("--dataset-scale-mm", "dataset_scale_mm", pos, "per-dataset scale (default: from train)"),
    ("--kind", "kind", str, "segments (PaintNet), multipath (baseline) or masks (path masks)"),
    ("--num-strokes", "num_strokes", pos_int, "multipath: strokes predicted"),
    ("--num-paths", "num_paths", pos_int, "masks: path queries (at least the most strokes)"),
    ("--stroke-points", "stroke_points", pos_int, "multipath: poses per stroke"),
    ("--encoder", "encoder", str, "encoder preset: paper, small or tiny"),
    ("--dropout", "dropout", fraction_below_one, "head dropout"),
    ("--val-fraction", "val_fraction", open_fraction, "share of train held out for validation"),
    ("--train-fraction", "train_fraction", positive_fraction, "train on this share of the train split"),
    ("--select-on", "select_on", str, "best checkpoint metric: val_pcd or val_loss"),
    ("--eval-every", "eval_every", pos_int, "validate + checkpoint every N epochs"),
    ("--grad-clip", "grad_clip", non_neg, "gradient norm clip (0: off)"),
    ("--seed", "seed", non_neg_int, "seed of the run (init, split, order, point sampling)"),
    ("--device", "device", str, "auto, cpu, cuda or cuda:N"),
    ("--precision", "precision", str, "auto, fp32 or bf16 (autocast)"),
    ("--num-threads", "num_threads", non_neg_int, "torch CPU threads (0: default)"),
    ("--init-from", "init_from", str, "initialise from this run (fine-tuning)"),
    ("--encoder-init", "encoder_init", str, "ModelNet PointNet++ SSG checkpoint for the encoder"),
    ("--head-init", "head_init", str, "output layer init: default (paper) or template"),
    ("--time-budget-min", "time_budget_min", pos, "wall-clock budget in minutes (epochs, LR)"),
    ("--data-workers", "data_workers", pos_int, "processes preprocessing uncached samples"),
    ("--aug-rotate-deg", "aug_rotate_deg", non_neg, "augment: rotate about z by up to ±deg"),
    ("--aug-mirror", "aug_mirror", options.boolean if hasattr(options, "boolean") else int,
     "augment: mirror half the samples (1/0)"),
    ("--aug-scale", "aug_scale", non_neg, "augment: scale jitter 1 ± this"),
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from paintnet.train.config import PRESETS

    p.add_argument(
        "--data", help="dataset root (default $PAINTNET_ROOT; on --resume, the run's own)"
    )
    p.add_argument("--category", help="category folder(s), comma separated for joint training")
    p.add_argument("--preset", default="quick", choices=sorted(PRESETS), help="starting values")
    p.add_argument("--out", help="run folder to create")
    p.add_argument("--resume", metavar="RUN", help="continue the run in RUN from its last.pt")
    p.add_argument(
        "--legacy-start-velocity",
        action="store_true",
        default=None,
        help="reproduce the reference code's L_b2e end-velocity bug (comparisons only)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--print-config", action="store_true", help="print the resolved config and exit")
    for flag, key, typ, text in _OVERRIDES:
        p.add_argument(flag, dest=key, type=typ, default=None, help=text)


def run(args: argparse.Namespace) -> int:
    from paintnet.errors import InputError
    from paintnet.io.layout import parse_categories, resolve_root
    from paintnet.train.config import build_config
    from paintnet.train.loop import resume, train

    if args.resume:
        root = resolve_root(args.data) if args.data or os.environ.get("PAINTNET_ROOT") else None
        summary = resume(
            args.resume, args.epochs, data_root=root, progress=not args.no_progress
        )
        print(json.dumps(summary, indent=2))
        return 0
    overrides = {key: getattr(args, key) for _, key, _, _ in _OVERRIDES}
    overrides["legacy_start_velocity"] = args.legacy_start_velocity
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
