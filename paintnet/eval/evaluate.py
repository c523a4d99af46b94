"""Evaluate a trained run on a dataset split: per-part and mean PCD, and paint coverage (PC).

The parts are preprocessed with the *run's* config and per-dataset scale (computed on its train
split), never with statistics of the evaluated split, and go through
:func:`paintnet.predict.infer_batches`, the inference path validation uses. PC comes from a
``coverage`` callable; :func:`simulated_coverage` is the open simulator's (:mod:`paintnet.sim`):
the predicted segments are each executed as their own stroke and compared with the full expert
program (paper §IV); film deposition is additive, so the paper's random execution order does not
change the result. With ``join`` (``tau`` or ``masks``) the segments are first joined into
strokes by :func:`paintnet.predict.joined_program` — the program ``paintnet predict --join``
writes — so PC is the learned program's alone, as ``paintnet simulate --timing-from
prediction.json --reference <expert> --reference-timing per-pose`` scores it. The simulator
is an approximation of the authors' proprietary one, so PC values are not comparable with the
paper's.

PC is reported under two timing rules (docs/TRAINING.md): ``pc_percent`` under the run's
per-pose timing (the predicted program sprays the train split's expert spray time for a part
of its area, :meth:`~paintnet.train.config.TrainConfig.part_timing`; runs without that fit keep
the train split's mean seconds per pose on every part; the expert runs at its recording
interval), and ``pc_constant_speed_percent`` with prediction and expert both at the constant gun
speed. A run that predates per-pose timing has only constant speed (``pc_timing`` says which
rule ``pc_percent`` used). PCD depends on the number of resampled GT poses L
(``pcd_traj_points``).

Outputs: ``DIR/metrics.json`` — ``{"mean": {"pcd", "pc_percent", "pc_constant_speed_percent",
"spray_time_ratio"}, "parts": [{"name", "category", "pcd", "pc_percent",
"pc_constant_speed_percent", "seconds_per_pose", "spray_time_s": {"prediction", "expert"}}],
"pc_timing", "pcd_traj_points", "join" (None: each segment its own stroke; else ``{"method",
"tau"}``), ...}`` (joined: every part also has ``strokes``) — and ``DIR/metrics.md`` (a
Markdown table).
"""

from __future__ import annotations

import json
import logging
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from paintnet.data.dataset import PaintNetDataset
from paintnet.data.spray_time import fallback_message, item_spray_time_s, part_area_mm2
from paintnet.errors import InputError
from paintnet.geometry.normalize import Normalization
from paintnet.io.atomic import atomic_write_text
from paintnet.io.layout import SamplePaths
from paintnet.model.runs import LoadedRun, load_run
from paintnet.model.samples import load_samples
from paintnet.predict import (
    INFER_BATCH,
    Prediction,
    infer_batches,
    joined_program,
    pace_surface,
    resolve_join_method,
)
from paintnet.program import Program, Timing

log = logging.getLogger(__name__)

Coverage = Callable[[SamplePaths, Program, Timing, Timing], float | None]
"""PC (%) of a program (mm) run with a timing on one dataset sample, relative to its expert
program run with the reference timing, or None."""


def simulated_coverage(params: Any = None) -> Coverage:
    """The open simulator's PC, with ``params`` (default :class:`paintnet.sim.SprayParams`).

    The part's evaluation surface and expert program are kept for the last sample, so scoring
    one sample under several timings prepares it once.
    """
    from paintnet.io.mesh import load_mesh
    from paintnet.io.trajectory import read_trajectory
    from paintnet.sim import SprayParams, evaluate_coverage, prepare_surface

    spray = params if params is not None else SprayParams()
    cache: dict[str, Any] = {}

    def coverage(
        sample: SamplePaths, program: Program, timing: Timing, reference_timing: Timing
    ) -> float | None:
        if cache.get("key") != sample.mesh:
            mesh = load_mesh(sample.mesh, check_scale=False)
            cache.update(
                key=sample.mesh,
                surface=prepare_surface(mesh, spray),
                reference=read_trajectory(sample.trajectory),
            )
        metrics = evaluate_coverage(
            cache["surface"], program, cache["reference"], spray, timing, reference_timing
        )
        pc = metrics.get("pc_percent")
        return None if pc is None or math.isnan(pc) else float(pc)

    return coverage


def pc_timings(
    cfg: Any, params: Any = None, area_mm2: float | None = None
) -> dict[str, tuple[Timing, Timing]]:
    """The (prediction, expert) timing behind each PC column of a run (``cfg``: TrainConfig) on
    a part of ``area_mm2`` (None: unknown, the run's part-independent rule).

    ``pc_percent``: the run's timing (per-pose, :meth:`TrainConfig.part_timing`; the expert at
    the data's recording interval); ``pc_constant_speed_percent``: both at the constant gun
    speed.
    """
    from paintnet.sim import SprayParams

    v = (params if params is not None else SprayParams()).gun_speed_mm_s
    const = Timing.constant_speed(v)
    timing = cfg.part_timing(area_mm2).timing
    if timing.rule == "per-pose":
        per_pose = (timing, Timing.per_pose(cfg.data.sample_dt_s))
    else:
        per_pose = (const, const)
    return {"pc_percent": per_pose, "pc_constant_speed_percent": (const, const)}


PC_COLUMNS = ("pc_percent", "pc_constant_speed_percent")


def evaluate_run(
    checkpoint: str | Path,
    data_root: str | Path,
    categories: list[str] | None = None,
    split: str = "test",
    coverage: Coverage | None = None,
    max_parts: int | None = None,
    device: str = "cpu",
    precision: str = "auto",
    batch_size: int = INFER_BATCH,
    run: LoadedRun | None = None,
    join: str | None = None,
    tau: float | None = None,
    pace: str | None = None,
) -> dict[str, Any]:
    """PCD per part of ``split``, and PC where a ``coverage`` callable is given.

    ``categories`` defaults to the run's own. Each part's predicted segments are scored by
    ``coverage`` as a program of one stroke per segment, in mm; with ``join`` (one of
    :data:`paintnet.predict.JOIN_METHODS`; ``tau`` default 0.15) as the strokes
    :func:`~paintnet.predict.joined_program` joins them into, as ``paintnet predict --join``
    does (PCD is always of the segments; without ``coverage`` ``join`` has nothing to change),
    paced as it paces them: ``pace`` one of :data:`~paintnet.postprocess.pace.PACE_RULES`,
    default ``area`` (the part's mesh is known here).
    """
    from paintnet.postprocess import DEFAULT_TAU
    from paintnet.postprocess.pace import PACE_RULES
    from paintnet.sim import segments_program

    run = run or load_run(checkpoint, device, precision)
    cfg = run.config
    method = resolve_join_method(join, run) if join is not None and coverage else None
    t_join = DEFAULT_TAU if tau is None else float(tau)
    with_masks = method == "masks"
    pace = "area" if pace is None else pace
    if pace not in PACE_RULES:
        raise InputError(f"pace must be one of {PACE_RULES}, got {pace!r}")
    timings = pc_timings(cfg)  # part-independent: the report's description of each column
    rate = cfg.spray_s_per_mm2  # None: a run from before part-scaled timing (logged)
    exponent = cfg.spray_area_exponent
    if rate is None and (msg := fallback_message(cfg.part_timing(None))) is not None:
        log.info(msg)
    cats = list(categories) if categories else list(cfg.categories)
    ds = PaintNetDataset(data_root, cats, split, cfg.data, cfg.dataset_scale_mm)
    n = len(ds) if max_parts is None else min(len(ds), max_parts)
    samples = load_samples(ds, list(range(n)), cfg.model)
    parts: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    for out in infer_batches(
        run.model, samples, run.device, run.precision, batch_size, with_masks=with_masks
    ):
        pred_np = out.output.cpu().numpy()
        logits, conf = (
            None if t is None else t.cpu().numpy() for t in (out.mask_logits, out.conf_logits)
        )
        for j, i in enumerate(out.indices):
            item = samples.items[i]
            row: dict[str, Any] = {
                "name": item["name"],
                "category": item["category"],
                "pcd": float(out.pcd[j]),
                **dict.fromkeys(PC_COLUMNS),
                "num_gt_poses": int(out.batch["num_poses"][j]),
            }
            if coverage is not None:
                norm = Normalization.from_dict(item["normalization"])
                area = _item_area_mm2(item, ds.samples[i])
                if method is None:
                    program = segments_program(norm.poses_from_model(pred_np[j]))
                else:  # the program `paintnet predict --join` writes for this part
                    pred = Prediction(
                        pred_np[j],
                        norm,
                        "mesh",
                        "mesh-vertex-mean",
                        item["name"],
                        mask_logits=None if logits is None else logits[j],
                        conf_logits=None if conf is None else conf[j],
                        area_mm2=area,
                    )
                    surf = None
                    if pace == "area":
                        from paintnet.io.mesh import load_mesh

                        surf = pace_surface(load_mesh(ds.samples[i].mesh, check_scale=False))
                    program = joined_program(pred, run, t_join, method, surf)
                    row["strokes"] = program.num_strokes
                part = pc_timings(cfg, area_mm2=area)
                for col, (t_pred, t_ref) in part.items():
                    row[col] = coverage(ds.samples[i], program, t_pred, t_ref)
                t_pred = part["pc_percent"][0]
                row["seconds_per_pose"] = t_pred.seconds_per_pose
                row["spray_time_s"] = {
                    "prediction": t_pred.spray_time_s(program),
                    "expert": item_spray_time_s(item),
                }
            parts.append(row)
    pcds = [p["pcd"] for p in parts]
    items, per_item = cfg.model.output_shape
    time_uniform = cfg.data.traj_sampling == "time-uniform"
    return {
        "run": run.run_dir,
        "checkpoint": run.checkpoint,
        "epoch": run.epoch,
        "split": split,
        "categories": cats,
        "kind": cfg.model.kind,
        "k_star": items,
        "lambda_points": per_item,
        "dataset_scale_mm": cfg.dataset_scale_mm,
        "precision": run.precision,
        "pcd_definition": "1e4 x pose-wise Chamfer, normalised 6-D space, vs all resampled GT poses",
        # PCD shrinks as L grows (denser GT), so every PCD is stated with its L
        "pcd_traj_points": cfg.data.traj_points if time_uniform else None,
        "pcd_traj_sampling": cfg.data.traj_sampling,
        "pc_source": "paintnet.sim (open approximation)" if coverage is not None else None,
        # which program PC scored: None = each predicted segment its own stroke
        "join": None
        if method is None
        else {"method": method, **({"tau": t_join} if method == "tau" else {}), "pace": pace},
        "pc_timing": {
            col: {
                "prediction": _describe(tp, rate if col == "pc_percent" else None, exponent),
                "expert": tr.describe(),
            }
            for col, (tp, tr) in timings.items()
        },
        "seconds": time.perf_counter() - t0,
        "mean": {
            "pcd": float(np.mean(pcds)) if pcds else None,
            **{col: _mean([p[col] for p in parts]) for col in PC_COLUMNS},
            # the predicted program's spray time over the expert's, per-pose rule, per part
            "spray_time_ratio": _mean([_spray_ratio(p) for p in parts]),
            **({"strokes": _mean([p.get("strokes") for p in parts])} if method else {}),
        },
        "parts": parts,
    }


def _item_area_mm2(item: dict[str, Any], sample: SamplePaths) -> float:
    """The part's area: the item's, or its mesh's for items cached before they carried it."""
    if "area_mm2" in item:
        return float(item["area_mm2"])
    from paintnet.io.mesh import load_mesh

    return part_area_mm2(load_mesh(sample.mesh, check_scale=False))


def _spray_ratio(part: dict[str, Any]) -> float | None:
    t = part.get("spray_time_s") or {}
    pred, ref = t.get("prediction"), t.get("expert")
    return pred / ref if pred is not None and ref else None


def _describe(
    timing: Timing, spray_s_per_mm2: float | None, exponent: float | None
) -> dict[str, Any]:
    """A column's prediction timing; the part-area rule has no one s/pose, so it states its fit."""
    if spray_s_per_mm2 is not None:
        return {
            "timing": "per-pose",
            "rule": "part-area",
            "spray_s_per_mm2": spray_s_per_mm2,
            "spray_area_exponent": exponent,
        }
    return timing.describe()


def _mean(values: list[float | None]) -> float | None:
    kept = [v for v in values if v is not None]
    return float(np.mean(kept)) if kept else None


def pcd_label(metrics: dict[str, Any]) -> str:
    """``PCD (L=1000)``: the ruler a PCD was measured at."""
    L = metrics.get("pcd_traj_points")
    return f"PCD (L={L})" if L else f"PCD ({metrics.get('pcd_traj_sampling', 'L unknown')})"


def _fmt(v: Any, digits: int = 2) -> str:
    return "—" if v is None else f"{v:.{digits}f}"


def _rule(metrics: dict[str, Any], col: str) -> str:
    """``per-pose 0.0123 s/pose`` / ``constant speed 400 mm/s``: how a PC column was timed."""
    t = (metrics.get("pc_timing") or {}).get(col, {}).get("prediction") or {}
    if t.get("rule") == "part-area":
        p = t.get("spray_area_exponent") or 1.0
        return f"per-pose, {t['spray_s_per_mm2'] * 1e6:.3g} s × (part area / m²)^{p:.2f}"
    if t.get("timing") == "per-pose":
        return f"per-pose {t['seconds_per_pose']:.4g} s/pose"
    if t.get("timing") == "constant-speed":
        return f"constant speed {t['gun_speed_mm_s']:.4g} mm/s"
    return "timing unknown"


def program_label(metrics: dict[str, Any]) -> str:
    """Which program PC scored: ``each segment its own stroke`` or ``joined by tau 0.15``."""
    j = metrics.get("join")
    if not j:
        return "each segment its own stroke"
    how = f"joined by tau {j['tau']:g}" if j["method"] == "tau" else "joined by path masks"
    return how + (", paced by area" if j.get("pace") == "area" else "")


def metrics_markdown(metrics: dict[str, Any]) -> str:
    """A Markdown table: one row per part, then the mean; every column says its rule."""
    pcd = pcd_label(metrics)
    pc1, pc2 = (f"PC % ({_rule(metrics, c)})" for c in PC_COLUMNS)
    joined = bool(metrics.get("join"))
    strokes_head, strokes_rule = (" strokes |", "---:|") if joined else ("", "")
    lines = [
        f"# Evaluation of `{metrics['run']}` on {'+'.join(metrics['categories'])} / {metrics['split']}",
        "",
        f"Checkpoint `{Path(metrics['checkpoint']).name}` (epoch {metrics['epoch']}), "
        f"{metrics['kind']} K*={metrics['k_star']} λ={metrics['lambda_points']}. "
        f"{pcd}: ×10⁴ in the normalised space against all L resampled GT poses; "
        "PC from the open simulator (not comparable with the paper's), under per-pose timing "
        "(the predicted program sprays the train split's expert time for the part's area, or, "
        "for older runs, every pose keeps the train split's mean seconds per pose) and at "
        f"constant speed (docs/TRAINING.md). PC scores the predicted program "
        f"{program_label(metrics)}.",
        "",
        f"| part | category | {pcd} | {pc1} | {pc2} |{strokes_head}",
        f"|---|---|---:|---:|---:|{strokes_rule}",
    ]
    for p in metrics["parts"]:
        strokes = f" {p.get('strokes', '—')} |" if joined else ""
        lines.append(
            f"| {p['name']} | {p['category']} | {_fmt(p['pcd'])} | "
            f"{_fmt(p.get('pc_percent'))} | {_fmt(p.get('pc_constant_speed_percent'))} |{strokes}"
        )
    m = metrics["mean"]
    strokes = f" **{_fmt(m.get('strokes'), 1)}** |" if joined else ""
    lines.append(
        f"| **mean** ({len(metrics['parts'])} parts) | | **{_fmt(m['pcd'])}** | "
        f"**{_fmt(m.get('pc_percent'))}** | **{_fmt(m.get('pc_constant_speed_percent'))}** |"
        f"{strokes}"
    )
    return "\n".join(lines) + "\n"


def write_metrics(out_dir: str | Path, metrics: dict[str, Any]) -> list[Path]:
    """Write ``metrics.json`` and ``metrics.md`` atomically into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    js, md = out / "metrics.json", out / "metrics.md"
    atomic_write_text(js, json.dumps(metrics, indent=2) + "\n")
    atomic_write_text(md, metrics_markdown(metrics))
    return [js, md]


def summary_line(metrics: dict[str, Any], path: str | Path) -> str:
    """One line for the CLI: mean PCD at its L and both PC columns with their rules."""
    m = metrics["mean"]
    pcs = ", ".join(
        f"{'n/a' if m.get(c) is None else f'{m[c]:.2f} %'} ({_rule(metrics, c)})"
        for c in PC_COLUMNS
    )
    return (
        f"{len(metrics['parts'])} parts: mean {pcd_label(metrics)} {_fmt(m['pcd'])}, "
        f"mean PC {pcs}, {program_label(metrics)} -> {path}"
    )
