"""Inference: a trained run + a part (mesh or point cloud) -> segments in mm in the part's frame.

Runs are read by :func:`load_run` (:mod:`paintnet.model.runs`, the one model loader, re-exported
here). The part is normalised exactly as the run's training data was: centred on its own mesh-vertex
mean and divided by the run's per-dataset scale (computed on the run's train split and stored in
its config). A point cloud has no vertices, so its *cloud mean* is the centre — close to, but not
the same as, the vertex mean the model was trained with; the prediction records which was used.
Mesh inputs are sampled with the same seeded Poisson-disk procedure as the dataset, so predicting
a dataset part gives the same input cloud as evaluation does.

:func:`infer_batches` is the one batched inference path (batch -> autocast -> model -> fp32
outputs and per-part PCD) that validation, ``paintnet evaluate`` and the experiments share;
:func:`forward` is its single-batch core, also behind :func:`predict_normalized`.

Outputs (:func:`write_prediction`): ``trajectory.txt`` (PaintNet format, each predicted segment
its own stroke id), ``segments.npy`` (raw normalised model output), ``prediction.json``
(normalisation, run, K*, λ, ..., and ``timing``: how the programs run — per-pose, each pose
the run's train-split expert spray time for the part's area / the output's pose intervals,
:func:`prediction_timing`, with ``timing_basis`` saying which rule and numbers set it — with
the final program's ``spray_time_s`` and ``cycle_time_s``), plus optionally the joined strokes
and exported programs (which carry the same timing).
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from paintnet.data.spray_time import PartTiming, fallback_message, part_area_mm2
from paintnet.errors import InputError
from paintnet.geometry.normalize import Normalization, max_vertex_distance_mm
from paintnet.io.atomic import atomic_save_npy, atomic_write_text
from paintnet.io.trajectory import write_trajectory
from paintnet.losses.pcd import batch_pcd
from paintnet.model.build import SAGroups, compute_groups
from paintnet.model.run_config import TrainConfig
from paintnet.model.runs import LoadedRun as LoadedRun
from paintnet.model.runs import load_run as load_run
from paintnet.model.runs import normalization_for as normalization_for
from paintnet.model.samples import SampleSet
from paintnet.program import Program
from paintnet.runtime import autocast

log = logging.getLogger(__name__)

INFER_BATCH = 16
"""Default parts per forward pass of :func:`infer_batches` (outputs do not depend on it)."""


@dataclass
class Prediction:
    """Model output for one part, with the transform back to millimetres."""

    segments: np.ndarray
    """``(K, L, 6)`` float32 in the normalised space (strokes ``(T, P, 6)`` for multipath)."""
    normalization: Normalization
    source: str
    """``mesh`` or ``points``."""
    center_from: str
    """``mesh-vertex-mean`` (as in training) or ``cloud-mean`` (point-cloud input)."""
    name: str = "part"
    info: dict[str, Any] = field(default_factory=dict)
    mask_logits: np.ndarray | None = None
    """``(K, Q)`` path-mask logits of a ``kind="masks"`` run (:mod:`paintnet.model.masks`)."""
    conf_logits: np.ndarray | None = None
    """``(Q,)`` path-confidence logits of a ``kind="masks"`` run."""
    area_mm2: float | None = None
    """The part's surface area (from its mesh; None for a point cloud), which sets how long
    the predicted program sprays (:func:`prediction_timing`)."""

    def segments_mm(self) -> np.ndarray:
        """``(K, L, 6)`` poses in mm, unit spray directions, in the part's own frame."""
        return self.normalization.poses_from_model(self.segments.astype(np.float64))

    def program(self) -> Program:
        """Each predicted segment as its own stroke (ids 0..K-1), in mm."""
        return Program.from_strokes(list(self.segments_mm()))


def mesh_input(cfg: TrainConfig, mesh: Any, name: str) -> tuple[np.ndarray, Normalization]:
    """Normalised input cloud ``(pc_points, 3)`` of a mesh, sampled as the dataset samples it."""
    from paintnet.data.dataset import sample_seed
    from paintnet.data.preprocess import sample_part_points

    norm = normalization_for(cfg, np.asarray(mesh.vertices))
    rng = np.random.default_rng(sample_seed(cfg.data.seed, name))
    pts = sample_part_points(mesh, cfg.data.pc_points, cfg.data.n_dense, rng)
    return norm.points_to_model(pts).astype(np.float32), norm


def cloud_input(
    cfg: TrainConfig, cloud_mm: np.ndarray, seed: int | None = None
) -> tuple[np.ndarray, Normalization]:
    """Normalised input from a scanned cloud: centred on its mean, subsampled to ``pc_points``."""
    cloud = np.asarray(cloud_mm, dtype=np.float64).reshape(-1, 3)
    norm = normalization_for(cfg, cloud)
    if cfg.data.normalization == "per-mesh":
        log.info(
            "per-mesh scale of a point cloud: %.1f mm (max distance from the cloud mean)",
            max_vertex_distance_mm(cloud),
        )
    rng = np.random.default_rng(cfg.data.seed if seed is None else seed)
    n = cfg.data.pc_points
    if len(cloud) < n:
        log.warning(
            "cloud has %d points, fewer than the run's %d: sampling with replacement", len(cloud), n
        )
    idx = rng.choice(len(cloud), size=n, replace=len(cloud) < n)
    return norm.points_to_model(cloud[np.sort(idx)]).astype(np.float32), norm


def forward(
    model: nn.Module,
    points: torch.Tensor,
    groups: SAGroups,
    device: torch.device,
    precision: str,
) -> torch.Tensor:
    """fp32 model output for one batch, without gradients; autocast wraps only the forward."""
    with torch.no_grad(), autocast(device, precision):
        out = model(points, groups=groups)
    return out.float()


def forward_paths(
    model: nn.Module,
    points: torch.Tensor,
    groups: SAGroups,
    device: torch.device,
    precision: str,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """fp32 ``(segments, mask_logits, conf_logits)`` of a ``kind="masks"`` model for one batch,
    in one forward pass, without gradients (the segments equal :func:`forward`'s)."""
    with torch.no_grad(), autocast(device, precision):
        out = model(points, groups=groups, with_masks=True)
    return out[0].float(), out[1].float(), out[2].float()


@dataclass
class BatchOutput:
    """One batch of :func:`infer_batches`: which samples, their collated batch, the outputs."""

    indices: list[int]
    batch: dict[str, Any]
    output: torch.Tensor
    """``(B, K, L, 6)`` fp32 model output in the normalised space, on the model's device."""
    pcd: list[float]
    """PCD ×10⁴ per part against all resampled GT poses (:func:`paintnet.losses.pcd.batch_pcd`)."""
    mask_logits: torch.Tensor | None = None
    """``(B, K, Q)`` fp32 path-mask logits, when :func:`infer_batches` was asked for masks."""
    conf_logits: torch.Tensor | None = None
    """``(B, Q)`` fp32 path-confidence logits, likewise."""


def infer_batches(
    model: nn.Module,
    samples: SampleSet,
    device: torch.device,
    precision: str,
    batch_size: int = INFER_BATCH,
    with_masks: bool = False,
) -> Iterator[BatchOutput]:
    """Run ``model`` in eval mode over ``samples`` in batches of ``batch_size``.

    ``with_masks`` (a ``kind="masks"`` model only) also returns the path masks of the same
    forward pass. The model's train/eval mode is restored afterwards, so validation can call
    this mid-training.
    """
    was_training = model.training
    model.eval()
    try:
        for start in range(0, len(samples), batch_size):
            idx = list(range(start, min(len(samples), start + batch_size)))
            batch = samples.batch(idx, device)
            points, groups = batch["points"], batch["groups"]
            logits = conf = None
            if with_masks:
                out, logits, conf = forward_paths(model, points, groups, device, precision)
            else:
                out = forward(model, points, groups, device, precision)
            pcd = batch_pcd(out, batch["poses"], batch["num_poses"]).cpu().tolist()
            yield BatchOutput(idx, batch, out, pcd, logits, conf)
    finally:
        model.train(was_training)


def predict_normalized(run: LoadedRun, points: np.ndarray) -> np.ndarray:
    """Model output ``(B, K, L, 6)`` (or ``(K, L, 6)``) for normalised clouds ``([B,] N, 3)``."""
    pts = np.asarray(points, dtype=np.float32)
    single = pts.ndim == 2
    if single:
        pts = pts[None]
    groups = compute_groups(pts, run.config.model).to_torch(run.device)
    x = torch.from_numpy(pts).to(run.device)
    arr = forward(run.model, x, groups, run.device, run.precision).cpu().numpy()
    return arr[0] if single else arr


def predict_normalized_paths(
    run: LoadedRun, points: np.ndarray
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """``(segments (B, K, L, 6), mask_logits (B, K, Q), conf_logits (B, Q))`` float32 for
    normalised clouds ``(B, N, 3)``, in one forward pass; the masks are None unless the run is
    ``kind="masks"``."""
    pts = np.asarray(points, dtype=np.float32)
    if run.config.model.kind != "masks":
        return predict_normalized(run, pts), None, None
    groups = compute_groups(pts, run.config.model).to_torch(run.device)
    x = torch.from_numpy(pts).to(run.device)
    out = forward_paths(run.model, x, groups, run.device, run.precision)
    segments, logits, conf = (t.cpu().numpy() for t in out)
    return segments, logits, conf


def _prediction(
    run: LoadedRun, pts: np.ndarray, norm: Normalization, source: str, center: str, name: str
) -> Prediction:
    segs, logits, conf = predict_normalized_paths(run, pts[None])
    return Prediction(
        segs[0],
        norm,
        source,
        center,
        name,
        mask_logits=None if logits is None else logits[0],
        conf_logits=None if conf is None else conf[0],
    )


def predict_mesh(
    run: LoadedRun, mesh_path: str | Path, units: str = "mm", strict: bool = False
) -> Prediction:
    """Predict for a mesh file; ``units``/``strict`` as in :func:`paintnet.io.mesh.load_mesh`."""
    from paintnet.io.mesh import load_mesh

    path = Path(mesh_path)
    return predict_loaded_mesh(run, load_mesh(path, units=units, strict=strict), path.stem)


def predict_loaded_mesh(run: LoadedRun, mesh: Any, name: str) -> Prediction:
    """Predict for a mesh already in memory (mm); ``name`` seeds its point sampling."""
    pts, norm = mesh_input(run.config, mesh, name)
    pred = _prediction(run, pts, norm, "mesh", "mesh-vertex-mean", name)
    pred.area_mm2 = part_area_mm2(mesh)
    return pred


def predict_cloud(run: LoadedRun, cloud_path: str | Path, units: str = "mm") -> Prediction:
    """Predict for a point-cloud file (in ``units``, see :func:`paintnet.io.mesh.to_millimetres`);
    the cloud mean is the centre (see module doc)."""
    from paintnet.io.mesh import load_point_cloud

    path = Path(cloud_path)
    pts, norm = cloud_input(run.config, load_point_cloud(path, units=units))
    return _prediction(run, pts, norm, "points", "cloud-mean", path.stem)


JOIN_METHODS = ("auto", "tau", "masks")
"""``tau``: intra-stroke concatenation (paper §IV-C); ``masks``: the run's path masks
(:mod:`paintnet.postprocess.masks`); ``auto``: masks for a ``kind="masks"`` run, else tau."""


def resolve_join_method(method: str, run: LoadedRun) -> str:
    """``tau`` or ``masks`` for ``method`` (one of :data:`JOIN_METHODS`) and this run."""
    if method not in JOIN_METHODS:
        raise InputError(f"join method must be one of {JOIN_METHODS}, got {method!r}")
    kind = run.config.model.kind
    if method == "auto":
        return "masks" if kind == "masks" else "tau"
    if method == "masks" and kind != "masks":
        raise InputError(f"joining by masks needs a run trained with --kind masks (this: {kind})")
    return method


@dataclass(frozen=True)
class PaceSurface:
    """The surface a joined program is paced on (:mod:`paintnet.postprocess.pace`): points on
    the part, their outward unit normals and the area each stands for."""

    points_mm: np.ndarray
    normals: np.ndarray
    areas_mm2: np.ndarray
    reach_mm: float


PACE_SAMPLE_MM2 = 100.0
"""Part area per pacing sample (one per 10 × 10 mm): on the first 20 `cpu` cuboid test parts
one per 20 × 20 mm gave joined PC 80.6 %, this 81.8 %, the simulator's own surface 82.2 %."""
PACE_MAX_SAMPLES = 100_000


def pace_surface(mesh: Any, seed: int = 0) -> PaceSurface:
    """:class:`PaceSurface` of a mesh in mm: area-uniform random surface samples (seeded), one
    per :data:`PACE_SAMPLE_MM2`, with their faces' normals. A mesh that is not watertight has no
    outside, so each sample is kept facing both ways (half the area each): a gun on either side
    of a sheet finds the side it faces. Cheap (milliseconds), so predict can pace by default."""
    import trimesh

    from paintnet.conventions import FOOTPRINT_RADIUS_MM
    from paintnet.postprocess.pace import REACH_FOOTPRINTS

    area = float(mesh.area)
    n = int(min(PACE_MAX_SAMPLES, max(1000, math.ceil(area / PACE_SAMPLE_MM2))))
    pts, face = trimesh.sample.sample_surface(mesh, n, seed=np.random.default_rng(seed))
    normals = np.asarray(mesh.face_normals, dtype=np.float64)[face]
    pts = np.asarray(pts, dtype=np.float64)
    areas = np.full(n, area / n)
    if not mesh.is_watertight:
        pts, normals, areas = (
            np.concatenate([pts, pts]),
            np.concatenate([normals, -normals]),
            np.concatenate([areas, areas]) / 2,
        )
    return PaceSurface(pts, normals, areas, REACH_FOOTPRINTS * FOOTPRINT_RADIUS_MM)


def joined_program(
    pred: Prediction,
    run: LoadedRun,
    tau: float,
    method: str = "tau",
    pace: PaceSurface | None = None,
) -> Program:
    """The predicted segments joined into strokes, in mm: by τ-concatenation (paper §IV-C) or,
    with ``method="masks"``, by the run's path masks (``auto`` picks as :data:`JOIN_METHODS`).

    ``pace``: re-space the poses along every stroke by the area they serve
    (:func:`paintnet.postprocess.pace.pace_by_area`: same paths and intervals, so the same
    spray time under per-pose timing); None: the poses where the network put them."""
    from paintnet.postprocess import join_segments

    method = resolve_join_method(method, run)
    if run.config.model.kind not in ("segments", "masks") or pred.segments.shape[1] < 2:
        raise InputError(
            "--join needs a segment model with λ >= 2 (this run predicts "
            f"{run.config.model.kind}, {pred.segments.shape[1]} poses each)"
        )
    if method == "masks":
        from paintnet.postprocess.masks import join_by_masks

        if pred.mask_logits is None or pred.conf_logits is None:
            raise InputError("this prediction holds no path masks to join by")
        strokes = join_by_masks(
            pred.segments.astype(np.float64),
            pred.mask_logits,
            pred.conf_logits,
            pred.normalization.weight_orient,
            run.config.data.overlap,
        )
    else:
        strokes = join_segments(
            pred.segments.astype(np.float64),
            tau,
            pred.normalization.weight_orient,
            run.config.data.overlap,
        )
    program = Program.from_strokes([pred.normalization.poses_from_model(s) for s in strokes])
    if pace is None:
        return program
    from paintnet.postprocess.pace import pace_by_area

    return pace_by_area(program, pace.points_mm, pace.normals, pace.areas_mm2, pace.reach_mm)


def prediction_timing(pred: Prediction, run: LoadedRun) -> PartTiming:
    """How ``pred``'s programs (segments or joined) are executed: the run's fitted expert spray
    time for the part's area, spread over the output's pose intervals
    (:meth:`~paintnet.model.run_config.TrainConfig.part_timing`); a fallback is logged."""
    pt = run.config.part_timing(pred.area_mm2)
    msg = fallback_message(pt)
    if msg is not None and pt.spray_s_per_mm2 is None:
        log.info(msg)  # an older run: its rule, said once per prediction
    elif msg is not None:
        log.warning(msg)  # a run that could scale the time, but the part's area is unknown
    return pt


def prediction_info(pred: Prediction, run: LoadedRun) -> dict[str, Any]:
    """The ``prediction.json`` payload."""
    cfg = run.config
    items, per_item = cfg.model.output_shape
    return {
        "name": pred.name,
        "source": pred.source,
        "center_from": pred.center_from,
        "normalization": pred.normalization.to_dict(),
        "normalization_mode": cfg.data.normalization,
        "run": run.run_dir,
        "checkpoint": run.checkpoint,
        "epoch": run.epoch,
        "kind": cfg.model.kind,
        "k_star": items,
        "lambda_points": per_item,
        "overlap": cfg.data.overlap,
        "pc_points": cfg.data.pc_points,
        "precision": run.precision,
        "segments_shape": list(pred.segments.shape),
        **pred.info,
    }


def write_prediction(
    out_dir: str | Path,
    pred: Prediction,
    run: LoadedRun,
    join: bool = False,
    tau: float | None = None,
    formats: tuple[str, ...] = (),
    export_options: dict[str, Any] | None = None,
    joined: Program | None = None,
    join_method: str = "tau",
    pace: PaceSurface | None = None,
) -> list[Path]:
    """Write trajectory.txt, segments.npy and prediction.json (+ joined / exported programs).

    ``joined`` passes strokes the caller already joined with ``tau`` (and paced with ``pace``,
    which then only records it), so they are not joined again; else ``pace`` paces the joined
    strokes (:func:`joined_program`).
    ``join_method`` (:data:`JOIN_METHODS`) picks τ-concatenation or the path masks; a masks run
    also writes its mask logits (``mask_logits.npy``, ``(K, Q)``) and path confidences.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = [out / "trajectory.txt", out / "segments.npy", out / "prediction.json"]
    program = pred.program()
    write_trajectory(written[0], program)
    atomic_save_npy(written[1], pred.segments.astype(np.float32))
    info = prediction_info(pred, run)
    part_time = prediction_timing(pred, run)
    timing = part_time.timing
    if pred.mask_logits is not None and pred.conf_logits is not None:
        atomic_save_npy(out / "mask_logits.npy", pred.mask_logits.astype(np.float32))
        written.append(out / "mask_logits.npy")
        info["path_confidence"] = (1.0 / (1.0 + np.exp(-pred.conf_logits))).round(4).tolist()
    final = program
    if join:
        from paintnet.postprocess import DEFAULT_TAU

        t = DEFAULT_TAU if tau is None else float(tau)
        method = resolve_join_method(join_method, run) if joined is None else "tau"
        final = joined if joined is not None else joined_program(pred, run, t, method, pace)
        write_trajectory(out / "trajectory_joined.txt", final)
        written.append(out / "trajectory_joined.txt")
        info["joined"] = {
            "method": method,
            "strokes": final.num_strokes,
            "file": "trajectory_joined.txt",
            **({"tau": t} if method == "tau" else {}),
        }
        info["joined"]["pace"] = "area" if pace is not None else "none"
    if formats:
        from paintnet.export import export_programs

        options = {"timing": timing, **(export_options or {})}
        files = export_programs(final, out / "export", formats, **options)
        written += files
        info["exported"] = {
            "formats": list(formats),
            "files": [str(f.relative_to(out)) for f in files],
            "program": "joined" if join else "segments",
        }
    # the sidecar contract: the timing every program here runs with, and the final one's times
    info["timing"] = timing.to_dict()
    info["timing_basis"] = part_time.to_dict()  # which rule set it, from which numbers
    info["timing_program"] = "joined" if join else "segments"
    info["spray_time_s"] = timing.spray_time_s(final)
    info["cycle_time_s"] = timing.cycle_time_s(final)
    atomic_write_text(written[2], json.dumps(info, indent=2, sort_keys=True) + "\n")
    return written
