"""The trainer: Adam + StepLR over cached samples, validation on a split carved from train,
atomic checkpoints, exact resume, CSV/TensorBoard logs, optional DDP under ``torchrun``.

Run folder::

    RUN/config.json     the full resolved config (plain JSON; also inside every checkpoint)
    RUN/splits.json     train / validation sample names (category/name)
    RUN/last.pt         model + optimiser + scheduler + RNG states, written every eval_every epochs
    RUN/best.pt         the weights with the best validation metric (model + config only)
    RUN/log.csv         one row per epoch; RUN/tb/ when tensorboard is installed
    RUN/summary.json    best epoch and metric, device, precision, time

Resume is exact: the data order comes from (seed, epoch) alone, neighbourhoods are fixed, and the
RNG states are restored, so N epochs straight and N/2 + resume N/2 give the same weights.
"""

from __future__ import annotations

import json
import logging
import math
import random
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from paintnet.data.dataset import mean_seconds_per_pose
from paintnet.errors import InputError
from paintnet.eval.pcd import batch_pcd
from paintnet.io.atomic import atomic_write_text, ensure_outside
from paintnet.losses import multipath_loss, paintnet_loss
from paintnet.model.build import build_model, load_modelnet_encoder
from paintnet.runtime import autocast, resolve_device, resolve_precision
from paintnet.train import checkpoint as ckpt
from paintnet.train.config import TrainConfig, config_summary
from paintnet.train.data import RunSplits, SampleSet, build_sample_sets, make_splits
from paintnet.train.distributed import (
    DistInfo,
    all_reduce_mean,
    barrier,
    init_distributed,
    shutdown,
)
from paintnet.train.logs import MetricsLog

log = logging.getLogger(__name__)

EVAL_BATCH = 16


def compute_loss(
    pred: torch.Tensor, batch: dict[str, Any], cfg: TrainConfig
) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """The run's training loss in fp32: PaintNet's L_y2s + α·L_b2e, or the multi-path Chamfer."""
    pred = pred.float()
    if cfg.model.kind == "multipath":
        loss = multipath_loss(pred, batch["fixed_strokes"], batch["num_fixed"])
        return loss, {"chamfer": loss.detach()}
    return paintnet_loss(
        pred,
        batch["segments"],
        batch["num_segments"],
        alpha=cfg.alpha,
        legacy_start_velocity=cfg.legacy_start_velocity,
    )


def per_part_pcd(pred: torch.Tensor, batch: dict[str, Any]) -> torch.Tensor:
    """PCD ×10⁴ per part: all predicted poses vs *all* resampled GT poses (reference §5.1)."""
    return batch_pcd(pred, batch["poses"], batch["num_poses"])


@torch.no_grad()
def evaluate_samples(
    model: nn.Module,
    samples: SampleSet,
    cfg: TrainConfig,
    device: torch.device,
    precision: str,
    batch_size: int = EVAL_BATCH,
) -> dict[str, Any]:
    """Mean loss and per-part PCD of ``model`` (eval mode) on ``samples``."""
    was_training = model.training
    model.eval()
    losses, pcds = [], []
    for s in range(0, len(samples), batch_size):
        idx = list(range(s, min(len(samples), s + batch_size)))
        batch = samples.batch(idx, device)
        with autocast(device, precision):
            pred = model(batch["points"], groups=batch["groups"])
        loss, _ = compute_loss(pred, batch, cfg)
        losses.append(float(loss) * len(idx))
        pcds.append(per_part_pcd(pred, batch).cpu())
    model.train(was_training)
    pcd = torch.cat(pcds) if pcds else torch.zeros(0)
    return {
        "loss": sum(losses) / max(1, len(samples)),
        "pcd": float(pcd.mean()) if len(pcd) else math.nan,
        "pcd_per_part": pcd.tolist(),
    }


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed % (2**32))  # noqa: NPY002  (code that still uses the global RNG)
    torch.manual_seed(seed)


def _resolve_scale(cfg: TrainConfig, root: Path) -> TrainConfig:
    """Fill ``dataset_scale_mm``: given > the init run's > computed on the train split(s)."""
    if cfg.data.normalization != "per-dataset" or cfg.dataset_scale_mm is not None:
        return cfg
    if cfg.init_from:
        src = TrainConfig.from_dict(ckpt.load_checkpoint(cfg.init_from)["config"])
        if src.dataset_scale_mm is not None:
            log.info("using the init run's per-dataset scale %.3f mm", src.dataset_scale_mm)
            return replace(cfg, dataset_scale_mm=src.dataset_scale_mm)
    from paintnet.data.dataset import dataset_scale_mm

    return replace(cfg, dataset_scale_mm=dataset_scale_mm(root, list(cfg.categories)))


def _init_weights(model: nn.Module, cfg: TrainConfig) -> None:
    if cfg.encoder_init:
        load_modelnet_encoder(model, cfg.encoder_init)
    if cfg.init_from:
        src = ckpt.load_checkpoint(cfg.init_from)
        own = model.state_dict()
        same = {k: v for k, v in src["model"].items() if k in own and own[k].shape == v.shape}
        skipped = sorted(set(own) - set(same))
        model.load_state_dict({**own, **same})
        log.info(
            "initialised %d tensors from %s%s",
            len(same),
            src["path"],
            f"; {len(skipped)} kept fresh (shape differs): {skipped[:4]}..." if skipped else "",
        )


def _write_json(path: Path, obj: Any) -> None:
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=True) + "\n")


def _module(model: nn.Module) -> nn.Module:
    return model.module if hasattr(model, "module") else model


def train(
    cfg: TrainConfig | None,
    data_root: str | Path,
    run_dir: str | Path,
    *,
    resume: bool = False,
    epochs: int | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """Train (or with ``resume=True`` continue) the run in ``run_dir``; returns the summary.

    On resume ``cfg`` may be None (the run's own config is used); ``epochs`` extends the run.
    """
    run_dir = Path(run_dir)
    root = Path(data_root)
    ensure_outside(run_dir, [root])
    state = None
    if resume:
        state = ckpt.load_checkpoint(run_dir / ckpt.LAST)
        cfg = TrainConfig.from_dict(state["config"])
    elif cfg is None:
        raise ValueError("a config is needed for a new run")
    elif (run_dir / ckpt.LAST).exists():
        raise InputError("run folder already holds a run; use --resume or another --out", run_dir)
    assert cfg is not None
    if epochs is not None:
        cfg = replace(cfg, epochs=int(epochs))
    if cfg.num_threads:
        torch.set_num_threads(cfg.num_threads)
    device = resolve_device(cfg.device)
    precision = resolve_precision(cfg.precision, device)
    info = init_distributed(device)
    try:
        return _train(cfg, root, run_dir, state, info, device, precision, progress)
    finally:
        shutdown(info)


def _train(
    cfg: TrainConfig,
    root: Path,
    run_dir: Path,
    state: dict[str, Any] | None,
    info: DistInfo,
    device: torch.device,
    precision: str,
    progress: bool,
) -> dict[str, Any]:
    if state is None:
        cfg = _resolve_scale(cfg, root)
        splits = make_splits(root, cfg)
    else:
        splits = RunSplits(**json.loads((run_dir / "splits.json").read_text(encoding="utf-8")))
    log.info(
        "%s (device %s, %s, %d process(es))",
        config_summary(cfg),
        device,
        precision,
        info.world_size,
    )
    train_set, val_set = build_sample_sets(root, cfg, splits)
    if cfg.seconds_per_pose is None:  # the train split's time per pose (train + val carve-out)
        cfg = replace(cfg, seconds_per_pose=mean_seconds_per_pose(train_set.items + val_set.items))
    per_rank = max(2, min(cfg.batch_size, len(train_set)) // info.world_size)

    seed_everything(cfg.seed)
    model = build_model(cfg.model, seed=cfg.seed).to(device)
    if state is None:
        _init_weights(model, cfg)
        if cfg.head_init == "template" and not cfg.init_from:
            from paintnet.train.template import apply_head_init

            apply_head_init(_module(model), train_set.items, cfg.seed)
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay, fused=True)
    sched = torch.optim.lr_scheduler.StepLR(opt, step_size=cfg.lr_step_size, gamma=cfg.lr_gamma)
    start_epoch, step = 0, 0
    best: dict[str, Any] = {"epoch": None, "metric": math.inf}
    if state is not None:
        model.load_state_dict(state["model"])
        opt.load_state_dict(state["optimizer"])
        sched.load_state_dict(state["scheduler"])
        start_epoch, step = int(state["epoch"]), int(state["step"])
        best = dict(state["extra"].get("best", best))
        best["metric"] = float(best["metric"])
        ckpt.set_rng_state(state["rng"])
    net: nn.Module = model
    if info.enabled:
        net = nn.parallel.DistributedDataParallel(
            model, device_ids=[device.index] if device.type == "cuda" else None
        )
    sampler = torch.utils.data.DistributedSampler(
        range(len(train_set)),
        num_replicas=info.world_size,
        rank=info.rank,
        shuffle=True,
        seed=cfg.seed,
        drop_last=True,
    )
    cfg_dict = cfg.to_dict()
    metrics = None
    if info.is_main:
        run_dir.mkdir(parents=True, exist_ok=True)
        _write_json(run_dir / "config.json", cfg_dict)
        _write_json(run_dir / "splits.json", splits.to_dict())
        metrics = MetricsLog(run_dir, resume=state is not None)
        metrics.truncate_after(start_epoch)
    bar = None
    if progress and info.is_main:
        from tqdm import tqdm

        bar = tqdm(total=cfg.epochs, initial=start_epoch, desc="train", unit="epoch")
    t0 = time.perf_counter()
    for epoch in range(start_epoch, cfg.epochs):
        sampler.set_epoch(epoch)
        order = list(sampler)
        n_batches = len(order) // per_rank
        net.train()
        sums: dict[str, float] = {}
        for b in range(n_batches):
            batch = train_set.batch(order[b * per_rank : (b + 1) * per_rank], device)
            with autocast(device, precision):
                pred = net(batch["points"], groups=batch["groups"])
            loss, terms = compute_loss(pred, batch, cfg)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            if cfg.grad_clip > 0:
                nn.utils.clip_grad_norm_(model.parameters(), cfg.grad_clip)
            opt.step()
            step += 1
            for k, v in {"loss": loss.detach(), **terms}.items():
                sums[k] = sums.get(k, 0.0) + float(v)
        lr = opt.param_groups[0]["lr"]
        sched.step()
        keys = sorted(sums)
        means = all_reduce_mean(
            torch.tensor([sums[k] / max(1, n_batches) for k in keys], dtype=torch.float64), info
        )
        row: dict[str, Any] = {"epoch": epoch + 1, "step": step, "lr": lr}
        row.update({f"train_{k}": float(v) for k, v in zip(keys, means.tolist())})
        done = epoch + 1
        if done % cfg.eval_every == 0 or done == cfg.epochs:
            val = evaluate_samples(model, val_set, cfg, device, precision)
            row.update({"val_loss": val["loss"], "val_pcd": val["pcd"]})
            metric = val["pcd"] if cfg.select_on == "val_pcd" else val["loss"]
            improved = metric < best["metric"]
            if improved:
                best = {"epoch": done, "metric": float(metric)}
            if info.is_main:
                if improved:
                    ckpt.save_checkpoint(
                        run_dir / ckpt.BEST,
                        model=model.state_dict(),
                        config=cfg_dict,
                        epoch=done,
                        step=step,
                        extra={"best": best, "val": {"loss": val["loss"], "pcd": val["pcd"]}},
                        with_rng=False,
                    )
                ckpt.save_checkpoint(
                    run_dir / ckpt.LAST,
                    model=model.state_dict(),
                    optimizer=opt.state_dict(),
                    scheduler=sched.state_dict(),
                    config=cfg_dict,
                    epoch=done,
                    step=step,
                    extra={"best": best},
                )
        row["seconds"] = time.perf_counter() - t0
        if metrics is not None:
            metrics.write(row)
        if bar is not None:
            bar.update(1)
            bar.set_postfix(
                loss=f"{row.get('train_loss', math.nan):.4g}",
                val_pcd=f"{row.get('val_pcd', math.nan):.4g}" if "val_pcd" in row else "-",
            )
        barrier(info)
    if bar is not None:
        bar.close()
    summary = {
        "best_epoch": best["epoch"],
        "best_" + cfg.select_on: best["metric"],
        "epochs": cfg.epochs,
        "steps": step,
        "device": str(device),
        "precision": precision,
        "world_size": info.world_size,
        "train_samples": len(train_set),
        "val_samples": len(val_set),
        "dataset_scale_mm": cfg.dataset_scale_mm,
        "seconds": time.perf_counter() - t0,
    }
    if info.is_main:
        if metrics is not None:
            metrics.close()
        _write_json(run_dir / "summary.json", summary)
    return summary
