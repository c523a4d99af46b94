"""The trainer: Adam + StepLR over cached samples, validation on a split carved from train,
atomic checkpoints, exact resume, CSV/TensorBoard logs, optional DDP under ``torchrun``.

Run folder::

    RUN/config.json     the full resolved config (plain JSON; also inside every checkpoint)
    RUN/splits.json     train / validation sample names (category/name)
    RUN/last.pt         model + optimiser + scheduler + RNG states, written every eval_every epochs
    RUN/best.pt         the weights with the best validation metric (model + config only)
    RUN/log.csv         one row per epoch; RUN/tb/ when tensorboard is installed
    RUN/summary.json    best epoch and metric, device, precision, time

:func:`train` starts a run, :func:`resume` continues one; both go through the same small steps
(load the data, build the model, restore a checkpoint, then per epoch: train, validate, save).
Validation runs through :func:`paintnet.predict.infer_batches`, the inference path that
``paintnet evaluate`` and the experiments use too.

Resume is exact: the data order comes from (seed, epoch) alone, neighbourhoods are fixed, and the
RNG states are restored, so N epochs straight and N/2 + resume N/2 give the same weights.
"""

from __future__ import annotations

import json
import logging
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import torch
from torch import nn

from paintnet.data.dataset import mean_seconds_per_pose, resolve_sample_dt, spray_rate_of_items
from paintnet.errors import InputError
from paintnet.io.atomic import atomic_write_text, ensure_outside
from paintnet.losses import multipath_loss, paintnet_loss
from paintnet.losses.masks import paintnet_mask_loss
from paintnet.model import checkpoint as ckpt
from paintnet.model.build import build_model, compile_model, load_modelnet_encoder
from paintnet.model.masks import PathMaskOutput
from paintnet.model.runs import open_checkpoint
from paintnet.model.samples import SampleSet
from paintnet.predict import INFER_BATCH, infer_batches
from paintnet.runtime import (
    autocast,
    keep_freed_memory,
    resolve_compile,
    resolve_device,
    resolve_precision,
    seed_everything,
    set_rng_state,
)
from paintnet.train.augment import augment_batch
from paintnet.train.bn import freeze_batchnorm, recompute_batchnorm
from paintnet.train.budget import Budget
from paintnet.train.config import TrainConfig, config_summary
from paintnet.train.data import RunSplits, build_sample_sets, make_splits
from paintnet.train.distributed import (
    DistInfo,
    all_reduce_mean,
    barrier,
    init_distributed,
    shutdown,
)
from paintnet.train.ema import WeightEMA
from paintnet.train.logs import MetricsLog

log = logging.getLogger(__name__)


def compute_loss(
    pred: torch.Tensor | PathMaskOutput, batch: dict[str, Any], cfg: TrainConfig
) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """The run's training loss in fp32: PaintNet's L_y2s + α·L_b2e, or the multi-path Chamfer;
    with path masks (a :class:`PathMaskOutput`, ``kind="masks"`` in training) also the mask and
    confidence terms. Segments alone (validation of a masks run) get PaintNet's loss."""
    if isinstance(pred, PathMaskOutput):
        return paintnet_mask_loss(
            pred.segments.float(),
            pred.mask_logits,
            pred.conf_logits,
            batch["segments"],
            batch["num_segments"],
            batch["segment_stroke"],
            alpha=cfg.alpha,
            legacy_start_velocity=cfg.legacy_start_velocity,
            mask_weight=cfg.mask_weight,
            conf_weight=cfg.mask_conf_weight,
        )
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
        pose_weight=cfg.pose_weight,
        gt_poses=batch.get("poses"),
        gt_num_poses=batch.get("num_poses"),
    )


def validate(
    model: nn.Module,
    samples: SampleSet,
    cfg: TrainConfig,
    device: torch.device,
    precision: str,
    batch_size: int = INFER_BATCH,
) -> dict[str, Any]:
    """Mean loss and per-part PCD of ``model`` on ``samples`` (its train/eval mode is kept)."""
    loss_sum, pcds = 0.0, []
    with torch.no_grad():
        for out in infer_batches(model, samples, device, precision, batch_size):
            loss, _ = compute_loss(out.output, out.batch, cfg)
            loss_sum += float(loss) * len(out.indices)
            pcds += out.pcd
    return {
        "loss": loss_sum / max(1, len(samples)),
        "pcd": float(torch.tensor(pcds, dtype=torch.float32).mean()) if pcds else math.nan,
        "pcd_per_part": pcds,
    }


def train(
    cfg: TrainConfig, data_root: str | Path, run_dir: str | Path, *, progress: bool = False
) -> dict[str, Any]:
    """Train a new run of ``cfg`` on ``data_root`` into ``run_dir``; returns the summary."""
    run_dir, root = Path(run_dir), Path(data_root)
    ensure_outside(run_dir, [root])
    if (run_dir / ckpt.LAST).exists():
        raise InputError("run folder already holds a run; use --resume or another --out", run_dir)
    return _run(cfg, root, run_dir, None, progress)


def resume(
    run_dir: str | Path,
    epochs: int | None = None,
    *,
    data_root: str | Path | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """Continue the run in ``run_dir`` from its ``last.pt``; ``epochs`` extends it.

    The data root is the one the run recorded unless ``data_root`` is given.
    """
    run_dir = Path(run_dir)
    last = open_checkpoint(run_dir / ckpt.LAST)
    state, cfg = last.state, last.config
    if epochs is not None:
        cfg = replace(cfg, epochs=int(epochs))
    recorded = state["extra"].get("data_root")
    if data_root is None and recorded is None:
        raise InputError("the run does not record its dataset root; pass --data", run_dir)
    root = Path(data_root if data_root is not None else recorded)
    ensure_outside(run_dir, [root])
    return _run(cfg, root, run_dir, state, progress)


@dataclass
class _Trainer:
    """Everything one training process holds between its steps."""

    cfg: TrainConfig
    root: Path
    run_dir: Path
    device: torch.device
    precision: str
    info: DistInfo
    train_set: SampleSet
    val_set: SampleSet
    model: nn.Module
    opt: torch.optim.Optimizer
    sched: torch.optim.lr_scheduler.LRScheduler
    net: nn.Module = field(init=False)
    epoch: int = 0
    step: int = 0
    best: dict[str, Any] = field(default_factory=lambda: {"epoch": None, "metric": math.inf})
    budget: Budget | None = None
    """Set with ``time_budget_min`` (:mod:`paintnet.train.budget`)."""
    stopped_by_budget: bool = False
    ema: WeightEMA | None = None
    """Set with ``ema_decay``: the averaged weights that validate and become ``best.pt``."""

    def __post_init__(self) -> None:
        self.net = self.model
        if self.info.enabled:
            ids = [self.device.index] if self.device.type == "cuda" else None
            self.net = nn.parallel.DistributedDataParallel(self.model, device_ids=ids)

    @property
    def per_rank(self) -> int:
        """Samples per process and step (at least 2, for BatchNorm)."""
        return max(2, min(self.cfg.batch_size, len(self.train_set)) // self.info.world_size)


def _run(
    cfg: TrainConfig, root: Path, run_dir: Path, state: dict[str, Any] | None, progress: bool
) -> dict[str, Any]:
    if cfg.num_threads:
        torch.set_num_threads(cfg.num_threads)
    device = resolve_device(cfg.device)
    precision = resolve_precision(cfg.precision, device)
    if device.type == "cpu":
        keep_freed_memory()
    info = init_distributed(device)
    budget = None
    if cfg.time_budget_min is not None:  # the clock starts before the data is loaded
        used = float(state["extra"].get("budget_used_s", 0.0)) if state is not None else 0.0
        budget = Budget(60.0 * cfg.time_budget_min, used_before_s=used)
    try:
        cfg, splits, train_set, val_set = _load_data(cfg, root, run_dir, state)
        log.info(
            "%s (device %s, %s, %d process(es))",
            config_summary(cfg),
            device,
            precision,
            info.world_size,
        )
        model = _build_model(cfg, train_set, state is None, device)
        if cfg.freeze_batchnorm and state is None:  # a resumed run keeps the frozen ones
            recompute_batchnorm(model, train_set, device, precision)
        if resolve_compile(cfg.compile, device, precision):
            log.info("torch.compile: the training steps run compiled (the first one compiles)")
            compile_model(model)  # type: ignore[arg-type]
        opt = torch.optim.Adam(
            model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay, fused=True
        )
        sched = torch.optim.lr_scheduler.StepLR(opt, step_size=cfg.lr_step_size, gamma=cfg.lr_gamma)
        t = _Trainer(
            cfg, root, run_dir, device, precision, info, train_set, val_set, model, opt, sched
        )
        t.budget = budget
        if cfg.ema_decay > 0:
            t.ema = WeightEMA(model, cfg.ema_decay)
        if state is not None:
            _restore(t, state)
        if info.is_main:
            run_dir.mkdir(parents=True, exist_ok=True)
            _write_json(run_dir / "config.json", cfg.to_dict())
            _write_json(run_dir / "splits.json", splits.to_dict())
        return _fit(t, progress, resumed=state is not None)
    finally:
        shutdown(info)


def _load_data(
    cfg: TrainConfig, root: Path, run_dir: Path, state: dict[str, Any] | None
) -> tuple[TrainConfig, RunSplits, SampleSet, SampleSet]:
    """The run's splits (new: carved now; resumed: as recorded) and its preloaded samples."""
    if cfg.data.sample_dt_s is None:  # the root's generator record, else PaintNet's 4 ms
        cfg = replace(cfg, data=resolve_sample_dt(cfg.data, root, list(cfg.categories)))
    if state is None:
        cfg = _resolve_scale(cfg, root)
        splits = make_splits(root, cfg)
    else:
        splits = RunSplits(**json.loads((run_dir / "splits.json").read_text(encoding="utf-8")))
    train_set, val_set = build_sample_sets(root, cfg, splits)
    if cfg.seconds_per_pose is None:  # the train split's time per pose (train + val carve-out)
        cfg = replace(cfg, seconds_per_pose=mean_seconds_per_pose(train_set.items + val_set.items))
    if cfg.spray_s_per_mm2 is None:  # ... and its spray time against part area
        fit = spray_rate_of_items(root, train_set.items + val_set.items)
        if fit is not None:
            log.info("predicted programs spray %s", fit.describe())
            cfg = replace(
                cfg, spray_s_per_mm2=fit.spray_s_per_mm2, spray_area_exponent=fit.area_exponent
            )
    return cfg, splits, train_set, val_set


def _resolve_scale(cfg: TrainConfig, root: Path) -> TrainConfig:
    """Fill ``dataset_scale_mm``: given > the init run's > computed on the train split(s)."""
    if cfg.data.normalization != "per-dataset" or cfg.dataset_scale_mm is not None:
        return cfg
    if cfg.init_from:
        src = open_checkpoint(cfg.init_from).config
        if src.dataset_scale_mm is not None:
            log.info("using the init run's per-dataset scale %.3f mm", src.dataset_scale_mm)
            return replace(cfg, dataset_scale_mm=src.dataset_scale_mm)
    from paintnet.data.dataset import dataset_scale_mm

    return replace(cfg, dataset_scale_mm=dataset_scale_mm(root, list(cfg.categories)))


def _build_model(
    cfg: TrainConfig, train_set: SampleSet, new: bool, device: torch.device
) -> nn.Module:
    """The seeded model on ``device``; a new run also gets its initial weights."""
    seed_everything(cfg.seed)
    model = build_model(cfg.model, seed=cfg.seed).to(device)
    if new:
        _init_weights(model, cfg)
        if cfg.head_init == "template" and not cfg.init_from:
            from paintnet.train.template import apply_head_init

            apply_head_init(model, train_set.items, cfg.seed)
    return model


def _init_weights(model: nn.Module, cfg: TrainConfig) -> None:
    if cfg.encoder_init:
        load_modelnet_encoder(model, cfg.encoder_init)
    if cfg.init_from:
        src = open_checkpoint(cfg.init_from).state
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


def _restore(t: _Trainer, state: dict[str, Any]) -> None:
    """Weights, optimiser, scheduler, counters, best metric and RNG states of a checkpoint."""
    t.model.load_state_dict(state["model"])
    t.opt.load_state_dict(state["optimizer"])
    t.sched.load_state_dict(state["scheduler"])
    t.epoch, t.step = int(state["epoch"]), int(state["step"])
    best = dict(state["extra"].get("best", t.best))
    t.best = {**best, "metric": float(best["metric"])}
    if t.ema is not None and "ema" in state["extra"]:
        t.ema.load_state_dict(state["extra"]["ema"])
    set_rng_state(state["rng"])


def _fit(t: _Trainer, progress: bool, resumed: bool) -> dict[str, Any]:
    """Epochs ``t.epoch .. cfg.epochs``: train, validate and checkpoint, log; the summary."""
    cfg, main = t.cfg, t.info.is_main
    metrics = MetricsLog(t.run_dir, resume=resumed) if main else None
    if metrics is not None:
        metrics.truncate_after(t.epoch)
    bar = _progress_bar(cfg.epochs, t.epoch) if progress and main else None
    sampler: torch.utils.data.DistributedSampler[int] = torch.utils.data.DistributedSampler(
        range(len(t.train_set)),  # type: ignore[arg-type]  # any sized sequence of indices
        num_replicas=t.info.world_size,
        rank=t.info.rank,
        shuffle=True,
        seed=cfg.seed,
        drop_last=True,
    )
    t0 = time.perf_counter()
    if t.budget is not None:
        t.budget.start_fit()
    while t.epoch < cfg.epochs:
        sampler.set_epoch(t.epoch)
        if t.budget is not None:  # the LR follows the share of the budget used
            for g in t.opt.param_groups:
                g["lr"] = cfg.lr * t.budget.lr_factor()
        row = _train_epoch(t, list(sampler))
        t.epoch += 1
        if t.budget is not None:
            t.budget.epoch_done()
        last = t.epoch == cfg.epochs
        if t.budget is not None and not _all_agree(t.budget.fits_another(), t.info):
            last = t.stopped_by_budget = True
        if t.epoch % cfg.eval_every == 0 or last:
            tv = time.perf_counter()
            row.update(_validate_and_save(t))
            if t.budget is not None:
                t.budget.last_val_s = time.perf_counter() - tv
        row["seconds"] = time.perf_counter() - t0
        if metrics is not None:
            metrics.write(row)
        if bar is not None:
            bar.update(1)
            bar.set_postfix(
                loss=f"{row.get('train_loss', math.nan):.4g}",
                val_pcd=f"{row['val_pcd']:.4g}" if "val_pcd" in row else "-",
            )
        barrier(t.info)
        if t.stopped_by_budget:
            break
    if bar is not None:
        bar.close()
    summary = _summary(t, time.perf_counter() - t0)
    if metrics is not None:
        metrics.close()
        _write_json(t.run_dir / "summary.json", summary)
    return summary


def _all_agree(flag: bool, info: DistInfo) -> bool:
    """``flag`` on every process (under DDP all ranks must stop at the same epoch)."""
    if not info.enabled:
        return flag
    return bool(all_reduce_mean(torch.tensor([float(flag)], dtype=torch.float64), info)[0] == 1.0)


def _progress_bar(total: int, initial: int) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, desc="train", unit="epoch")


def _train_epoch(t: _Trainer, order: list[int]) -> dict[str, Any]:
    """One pass over this process's share of ``order``; the epoch's log row (mean terms, lr)."""
    cfg, n_batches = t.cfg, len(order) // t.per_rank
    t.net.train()
    if cfg.freeze_batchnorm:
        freeze_batchnorm(t.net)
    sums: dict[str, float] = {}
    for b in range(n_batches):
        batch = t.train_set.batch(order[b * t.per_rank : (b + 1) * t.per_rank], t.device)
        batch = augment_batch(
            batch,
            rotate_deg=cfg.aug_rotate_deg,
            mirror=cfg.aug_mirror,
            scale=cfg.aug_scale,
            seed=cfg.seed + 7919 * t.info.rank,
            step=t.step,
        )
        with autocast(t.device, t.precision):
            if cfg.model.kind == "masks":
                pred = t.net(batch["points"], groups=batch["groups"], with_masks=True)
            else:
                pred = t.net(batch["points"], groups=batch["groups"])
        loss, terms = compute_loss(pred, batch, cfg)
        t.opt.zero_grad(set_to_none=True)
        loss.backward()
        if cfg.grad_clip > 0:
            nn.utils.clip_grad_norm_(t.model.parameters(), cfg.grad_clip)
        t.opt.step()
        if t.ema is not None:
            t.ema.update(t.model)
        t.step += 1
        for k, v in {"loss": loss.detach(), **terms}.items():
            sums[k] = sums.get(k, 0.0) + float(v)
    lr = t.opt.param_groups[0]["lr"]
    t.sched.step()
    keys = sorted(sums)
    means = all_reduce_mean(
        torch.tensor([sums[k] / max(1, n_batches) for k in keys], dtype=torch.float64), t.info
    )
    row: dict[str, Any] = {"epoch": t.epoch + 1, "step": t.step, "lr": lr}
    row.update({f"train_{k}": float(v) for k, v in zip(keys, means.tolist())})
    return row


def _validate_and_save(t: _Trainer) -> dict[str, float]:
    """Validate; save ``best.pt`` when the selection metric improved and ``last.pt`` always.

    With an EMA the averaged weights are validated and saved as best; ``last.pt`` keeps the
    live weights and the EMA state; the live weights' PCD is logged as ``val_pcd_live``."""
    scored = t.ema.model if t.ema is not None else t.model
    val = validate(scored, t.val_set, t.cfg, t.device, t.precision)
    metric = val["pcd"] if t.cfg.select_on == "val_pcd" else val["loss"]
    improved = metric < t.best["metric"]
    if improved:
        t.best = {"epoch": t.epoch, "metric": float(metric)}
    if t.info.is_main:
        common: dict[str, Any] = {"config": t.cfg.to_dict(), "epoch": t.epoch}
        if improved:
            ckpt.save_checkpoint(
                t.run_dir / ckpt.BEST,
                model=scored.state_dict(),
                **common,
                step=t.step,
                extra={"best": t.best, "val": {"loss": val["loss"], "pcd": val["pcd"]}},
                with_rng=False,
            )
        ckpt.save_checkpoint(
            t.run_dir / ckpt.LAST,
            model=t.model.state_dict(),
            **common,
            optimizer=t.opt.state_dict(),
            scheduler=t.sched.state_dict(),
            step=t.step,
            extra={
                "best": t.best,
                "data_root": str(t.root),
                "budget_used_s": t.budget.used() if t.budget is not None else 0.0,
                **({"ema": t.ema.state_dict()} if t.ema is not None else {}),
            },
        )
    row = {"val_loss": val["loss"], "val_pcd": val["pcd"]}
    if t.ema is not None:  # the live weights too, for the record (what the EMA buys)
        row["val_pcd_live"] = validate(t.model, t.val_set, t.cfg, t.device, t.precision)["pcd"]
    return row


def _summary(t: _Trainer, seconds: float) -> dict[str, Any]:
    return {
        "best_epoch": t.best["epoch"],
        "best_" + t.cfg.select_on: t.best["metric"],
        "epochs": t.cfg.epochs,
        "steps": t.step,
        "device": str(t.device),
        "precision": t.precision,
        "compiled": resolve_compile(t.cfg.compile, t.device, t.precision),
        "world_size": t.info.world_size,
        "train_samples": len(t.train_set),
        "val_samples": len(t.val_set),
        "dataset_scale_mm": t.cfg.dataset_scale_mm,
        "seconds": seconds,
        "time_budget_min": t.cfg.time_budget_min,
        "stopped_by_budget": t.stopped_by_budget,
        "budget_used_s": t.budget.used() if t.budget is not None else None,
    }


def _write_json(path: Path, obj: Any) -> None:
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=True) + "\n")
