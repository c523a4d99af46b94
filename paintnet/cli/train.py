"""``paintnet train``: train a PaintNet segment predictor (or a baseline) on a dataset root."""

from __future__ import annotations

import argparse
import json
import os

HELP = "train the PaintNet segment predictor (or a baseline) from a preset"

# (flag, config key, type, help)
_OVERRIDES: tuple[tuple[str, str, type, str], ...] = (
    ("--epochs", "epochs", int, "training epochs"),
    ("--batch-size", "batch_size", int, "global batch size (split across torchrun processes)"),
    ("--lr", "lr", float, "Adam learning rate"),
    ("--lr-step-size", "lr_step_size", int, "StepLR period in epochs (LR x0.5 each period)"),
    ("--lr-gamma", "lr_gamma", float, "StepLR factor"),
    ("--weight-decay", "weight_decay", float, "Adam weight decay"),
    ("--alpha", "alpha", float, "weight of the attraction loss L_b2e"),
    ("--lambda-points", "lambda_points", int, "poses per segment (1: point-wise baseline)"),
    ("--overlap", "overlap", int, "poses shared by consecutive segments"),
    ("--traj-points", "traj_points", int, "poses kept by time-uniform resampling"),
    ("--pred-poses", "pred_poses", int, "predicted pose budget fixing K* (default traj points)"),
    ("--pc-points", "pc_points", int, "points in the encoder's input cloud"),
    ("--n-dense", "n_dense", int, "dense surface points the input cloud is drawn from"),
    ("--traj-sampling", "traj_sampling", str, "time-uniform (paper) or equal-spaced"),
    ("--equal-spacing", "equal_spacing", float, "spacing of equal-spaced resampling (6-D units)"),
    ("--normalization", "normalization", str, "per-dataset (paper), per-mesh or none"),
    ("--dataset-scale-mm", "dataset_scale_mm", float, "per-dataset scale (default: from train)"),
    ("--kind", "kind", str, "segments (PaintNet) or multipath (multi-path regression baseline)"),
    ("--num-strokes", "num_strokes", int, "multipath: strokes predicted"),
    ("--stroke-points", "stroke_points", int, "multipath: poses per stroke"),
    ("--encoder", "encoder", str, "encoder preset: paper, small or tiny"),
    ("--dropout", "dropout", float, "head dropout"),
    ("--val-fraction", "val_fraction", float, "share of train held out for validation"),
    ("--train-fraction", "train_fraction", float, "train on this share of the train split"),
    ("--select-on", "select_on", str, "best checkpoint metric: val_pcd or val_loss"),
    ("--eval-every", "eval_every", int, "validate + checkpoint every N epochs"),
    ("--grad-clip", "grad_clip", float, "gradient norm clip (0: off)"),
    ("--seed", "seed", int, "seed of the run (init, split, order, point sampling)"),
    ("--device", "device", str, "auto, cpu, cuda or cuda:N"),
    ("--precision", "precision", str, "auto, fp32 or bf16 (autocast)"),
    ("--num-threads", "num_threads", int, "torch CPU threads (0: default)"),
    ("--init-from", "init_from", str, "initialise from this run (fine-tuning)"),
    ("--encoder-init", "encoder_init", str, "ModelNet PointNet++ SSG checkpoint for the encoder"),
    ("--head-init", "head_init", str, "output layer init: default (paper) or template"),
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
