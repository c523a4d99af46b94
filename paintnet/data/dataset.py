"""The training dataset: parts + expert programs -> normalised clouds, poses and λ-segments.

Items are dicts of numpy arrays (float32) so that they pickle cheaply into workers; batching
pads them and adds explicit lengths (see :mod:`paintnet.conventions`). Preprocessed samples are
cached on disk *outside* the dataset folder (``$PAINTNET_CACHE`` or ``~/.cache/paintnet``), keyed
by every preprocessing parameter (the resolved ``sample_dt_s`` included), the normalisation, the
seed and the input files' contents.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from paintnet.config_keys import JsonConfig, setting
from paintnet.conventions import (
    LAMBDA_POINTS,
    OVERLAP,
    PAPER_SCALE_FACTORS_MM,
    PC_POINTS,
    SAMPLE_DT_S,
    WEIGHT_ORIENT,
)
from paintnet.data.preprocess import (
    resample_equal_spaced,
    resample_time_uniform,
    sample_part_points,
    seconds_per_resampled_pose,
)
from paintnet.data.segments import make_segments
from paintnet.data.spray_time import (
    SprayRateFit,
    fit_spray_rate,
    item_spray_time_s,
    part_area_mm2,
)
from paintnet.errors import InputError
from paintnet.geometry.normalize import (
    NORMALIZATION_MODES,
    Normalization,
    make_normalization,
    max_vertex_distance_mm,
)
from paintnet.io.atomic import atomic_open
from paintnet.io.generated import recorded_sample_dt_s
from paintnet.io.layout import SamplePaths, list_samples, sample_paths
from paintnet.io.mesh import load_mesh
from paintnet.io.trajectory import read_trajectory
from paintnet.program import Program

log = logging.getLogger(__name__)

CACHE_VERSION = 2  # 2: items carry seconds_per_pose
TRAJ_SAMPLINGS = ("time-uniform", "equal-spaced")


@dataclass(frozen=True)
class PreprocessConfig(JsonConfig):
    """Every parameter that turns a part and its program into a training sample."""

    CONFIG_NAME = "preprocessing config"

    pc_points: int = setting(PC_POINTS, low=1)
    """Points in the encoder's input cloud."""
    n_dense: int = setting(10000, low=1)
    """Dense Poisson-disk points the cloud is subsampled from."""
    traj_points: int = setting(2000, low=1)
    """Poses kept by time-uniform resampling (the paper's L)."""
    traj_sampling: str = setting("time-uniform", choices=TRAJ_SAMPLINGS)
    """``time-uniform`` (PaintNet) or ``equal-spaced`` (MaskPlanner)."""
    equal_spacing: float = setting(0.05, low=0, low_open=True)
    """Distance between kept poses for ``equal-spaced``, normalised 6-D units."""
    lambda_points: int = setting(LAMBDA_POINTS, "poses per segment (1: point-wise baseline)", low=1)
    overlap: int = setting(OVERLAP, "poses shared by consecutive segments", low=0)
    normalization: str = setting("per-dataset", choices=NORMALIZATION_MODES)
    """``per-dataset`` (paper), ``per-mesh`` or ``none``."""
    weight_orient: float = WEIGHT_ORIENT
    sample_dt_s: float | None = setting(None, low=0, low_open=True)
    """Seconds between consecutive recorded poses of the dataset's programs, which with the
    resampling give each sample's ``seconds_per_pose`` (spray times, films). Default: the
    dataset root's ``paintnet_generate.json`` (``paintnet generate --dt-s``), else PaintNet's
    0.004 s; resolved when a dataset is opened (:func:`resolve_sample_dt`), stored by a run."""
    seed: int = 0
    """Seeds the point sampling of every sample (combined with the sample's name)."""

    def __post_init__(self) -> None:
        if self.traj_sampling not in TRAJ_SAMPLINGS:
            raise ValueError(f"traj_sampling must be one of {TRAJ_SAMPLINGS}")
        if self.normalization not in NORMALIZATION_MODES:
            raise ValueError(f"normalization must be one of {NORMALIZATION_MODES}")
        if self.pc_points < 1 or self.traj_points < 1:
            raise ValueError("pc_points and traj_points must be positive")
        if not 0 <= self.overlap < self.lambda_points:
            raise ValueError("overlap must be in [0, lambda_points)")
        if self.sample_dt_s is not None and not self.sample_dt_s > 0:
            raise ValueError(f"sample_dt_s must be > 0 seconds, got {self.sample_dt_s}")

    @property
    def dt_s(self) -> float:
        """``sample_dt_s``, which must be resolved (:func:`resolve_sample_dt`)."""
        if self.sample_dt_s is None:
            raise ValueError("sample_dt_s is not resolved against a dataset root yet")
        return self.sample_dt_s


def resolve_sample_dt(
    cfg: PreprocessConfig, root: str | Path, categories: list[str] | str
) -> PreprocessConfig:
    """``cfg`` with ``sample_dt_s`` filled: kept when given (a warning when the root's generator
    record says otherwise), else the record's interval (:mod:`paintnet.io.generated`), else
    PaintNet's 4 ms. The record's categories must agree (an :class:`InputError` naming it)."""
    cats = [categories] if isinstance(categories, str) else list(categories)
    recorded = recorded_sample_dt_s(root, cats)
    if cfg.sample_dt_s is None:
        if recorded is None:
            return replace(cfg, sample_dt_s=SAMPLE_DT_S)
        log.info("poses recorded every %g s (%s)", recorded[0], recorded[1])
        return replace(cfg, sample_dt_s=recorded[0])
    if recorded is not None and not math.isclose(cfg.sample_dt_s, recorded[0], rel_tol=1e-9):
        log.warning(
            "sample_dt_s is %g s but %s records a pose every %g s: spray times follow %g s",
            cfg.sample_dt_s,
            recorded[1],
            recorded[0],
            cfg.sample_dt_s,
        )
    return cfg


def sample_seed(seed: int, name: str) -> np.random.SeedSequence:
    """A per-sample seed from the run seed and the sample's name (order-independent)."""
    digest = hashlib.sha256(name.encode()).digest()
    return np.random.SeedSequence([seed, int.from_bytes(digest[:8], "little")])


def preprocess_sample(
    mesh,  # trimesh.Trimesh, mm
    program: Program,
    cfg: PreprocessConfig,
    dataset_scale_mm: float | None,
    seed: np.random.SeedSequence | int,
) -> dict[str, Any]:
    """One training sample from a part and its expert program (all arrays float32/int64)."""
    norm = make_normalization(mesh.vertices, cfg.normalization, dataset_scale_mm, cfg.weight_orient)
    pts = sample_part_points(mesh, cfg.pc_points, cfg.n_dense, np.random.default_rng(seed))
    if cfg.traj_sampling == "time-uniform":
        poses_mm, sidx = resample_time_uniform(program.poses, program.stroke_index, cfg.traj_points)
        poses = norm.poses_to_model(poses_mm)
    else:
        poses, sidx = resample_equal_spaced(
            norm.poses_to_model(program.poses), program.stroke_index, cfg.equal_spacing
        )
    seg = make_segments(poses, sidx, cfg.lambda_points, cfg.overlap)
    spp = seconds_per_resampled_pose(program.stroke_index, sidx, cfg.dt_s)
    return {
        "points": norm.points_to_model(pts).astype(np.float32),
        "poses": poses.astype(np.float32),
        "pose_stroke": sidx.astype(np.int64),
        "segments": seg.segments.astype(np.float32),
        "segment_stroke": seg.stroke_index.astype(np.int64),
        "dropped_strokes": np.asarray(seg.dropped_strokes, dtype=np.int64),
        "normalization": norm.to_dict(),
        # spray seconds each resampled pose stands for (NaN: no stroke of two poses)
        "seconds_per_pose": np.float64(np.nan if spp is None else spp),
        # the part's surface (mm²), for the run's spray seconds per mm² (paintnet.data.spray_time);
        # items cached before it existed lack it and the area is read from the mesh instead
        "area_mm2": np.float64(part_area_mm2(mesh)),
    }


def mean_seconds_per_pose(items: list[dict[str, Any]]) -> float | None:
    """Mean spray seconds per resampled pose over preprocessed items (a run's train split):
    the per-pose timing its predictions are executed with. None when no item has one."""
    vals = [float(it["seconds_per_pose"]) for it in items if "seconds_per_pose" in it]
    vals = [v for v in vals if np.isfinite(v)]
    return float(np.mean(vals)) if vals else None


def spray_rate_of_items(root: str | Path, items: list[dict[str, Any]]) -> SprayRateFit | None:
    """The expert's spray time against part area over preprocessed items of ``root`` (a run's
    train split; :func:`paintnet.data.spray_time.fit_spray_rate`). An item's area
    comes from the item, or from its mesh when it was cached before items carried it. None
    when no item has a spray time."""
    times, areas = [], []
    for it in items:
        t = item_spray_time_s(it)
        if t is None:
            continue
        area = it.get("area_mm2")
        if area is None:
            mesh = sample_paths(root, str(it["category"]), str(it["name"])).mesh
            area = part_area_mm2(load_mesh(mesh, check_scale=False))
        times.append(t)
        areas.append(float(area))
    try:
        return fit_spray_rate(times, areas)
    except ValueError:
        return None


def dataset_scale_mm(
    root: str | Path, categories: list[str], use_paper_constants: bool = True
) -> float:
    """The per-dataset factor of ``categories``: mean over their *train* meshes of the max vertex
    distance from the vertex mean. For the real PaintNet keys (e.g. ``cuboids-v1``) the paper's
    constants are used so that runs match the authors' normalisation exactly."""
    key = "-".join(categories)
    if use_paper_constants and key in PAPER_SCALE_FACTORS_MM:
        return PAPER_SCALE_FACTORS_MM[key]
    dists = [
        max_vertex_distance_mm(load_mesh(sp.mesh, check_scale=False).vertices)
        for sp in list_samples(root, categories, "train")
    ]
    if not dists:
        raise InputError(f"train split of {key} is empty; cannot compute the scale", root)
    return float(np.mean(dists))


def default_cache_dir() -> Path:
    env = os.environ.get("PAINTNET_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "paintnet"


def _file_digest(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


class PaintNetDataset:
    """A torch-style map dataset over one split of one or several categories.

    ``dataset_scale_mm`` is required for ``per-dataset`` normalisation and must come from the
    *train* split (:func:`dataset_scale_mm`); runs store it so that evaluation and inference use
    the same value. ``names`` restricts the samples (e.g. a validation subset of train).
    """

    def __init__(
        self,
        root: str | Path,
        categories: list[str] | str,
        split: str,
        cfg: PreprocessConfig,
        dataset_scale_mm: float | None = None,
        names: list[str] | None = None,
        cache_dir: str | Path | None = None,
        use_cache: bool = True,
    ) -> None:
        self.root = Path(root)
        self.categories = [categories] if isinstance(categories, str) else list(categories)
        self.split = split
        self.cfg = resolve_sample_dt(cfg, self.root, self.categories)
        if cfg.normalization == "per-dataset" and dataset_scale_mm is None:
            raise ValueError(
                "per-dataset normalisation needs dataset_scale_mm from the train split"
            )
        self.scale_mm = dataset_scale_mm
        samples = list_samples(self.root, self.categories, split)
        if names is not None:
            wanted = set(names)
            samples = [s for s in samples if s.name in wanted]
        self.samples: list[SamplePaths] = samples
        self.cache_dir = Path(cache_dir) if cache_dir is not None else default_cache_dir()
        self.use_cache = use_cache
        self._memory: dict[int, dict[str, Any]] = {}
        root_resolved = self.root.resolve()
        cache_resolved = self.cache_dir.resolve()
        if use_cache and (
            cache_resolved == root_resolved or root_resolved in cache_resolved.parents
        ):
            raise InputError("the cache must live outside the dataset folder", self.cache_dir)

    def __len__(self) -> int:
        return len(self.samples)

    def _cache_key(self, sp: SamplePaths) -> str:
        payload = {
            "v": CACHE_VERSION,
            "cfg": self.cfg.to_dict(),
            "scale_mm": self.scale_mm,
            "mesh": _file_digest(sp.mesh),
            "trajectory": _file_digest(sp.trajectory),
            "name": sp.name,
        }
        return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()[:32]

    def _load(self, sp: SamplePaths) -> dict[str, Any]:
        mesh = load_mesh(sp.mesh, check_scale=False)
        program = read_trajectory(sp.trajectory)
        return preprocess_sample(
            mesh, program, self.cfg, self.scale_mm, sample_seed(self.cfg.seed, sp.name)
        )

    def _cache_path(self, sp: SamplePaths) -> Path | None:
        return self.cache_dir / f"{self._cache_key(sp)}.npz" if self.use_cache else None

    @staticmethod
    def _read_cache(path: Path | None) -> dict[str, Any] | None:
        if path is None or not path.is_file():
            return None
        try:
            with np.load(path, allow_pickle=False) as z:
                item = {k: z[k] for k in z.files if k != "normalization_json"}
                item["normalization"] = json.loads(str(z["normalization_json"]))
                return item
        except (OSError, ValueError, KeyError):
            log.warning("ignoring unreadable cache file %s", path)
            return None

    def _store(self, i: int, item: dict[str, Any], path: Path | None) -> dict[str, Any]:
        if path is not None:
            arrays = {k: v for k, v in item.items() if k != "normalization"}
            with atomic_open(path, "wb") as f:
                np.savez(f, normalization_json=json.dumps(item["normalization"]), **arrays)
        sp = self.samples[i]
        item = {**item, "name": sp.name, "category": sp.category, "index": i}
        self._memory[i] = item
        return item

    def __getitem__(self, i: int) -> dict[str, Any]:
        if i in self._memory:
            return self._memory[i]
        sp = self.samples[i]
        path = self._cache_path(sp)
        item = self._read_cache(path)
        if item is not None:
            return self._store(i, item, None)
        return self._store(i, self._load(sp), path)

    def prefetch(
        self,
        indices: list[int] | None = None,
        workers: int = 1,
        progress: Callable[[int], None] | None = None,
    ) -> None:
        """Preprocess the samples not yet in memory or in the cache in ``workers`` processes
        (the slow step on a first run: Poisson-disk sampling and reading the trajectory text,
        ~0.3–0.5 s per part on one core); items are the same as :meth:`__getitem__`'s.
        ``progress(1)`` is called per sample preprocessed."""
        todo, jobs = [], []
        for i in range(len(self)) if indices is None else indices:
            if i in self._memory:
                continue
            sp = self.samples[i]
            path = self._cache_path(sp)
            item = self._read_cache(path)
            if item is not None:
                self._store(i, item, None)
                continue
            todo.append((i, path))
            jobs.append((str(sp.mesh), str(sp.trajectory), self.cfg, self.scale_mm, sp.name))
        if not jobs:
            return
        results: Iterable[dict[str, Any]]
        if workers <= 1 or len(jobs) < 2:
            results = map(_preprocess_job, jobs)
        else:
            import multiprocessing as mp

            pool = mp.get_context("spawn").Pool(min(int(workers), len(jobs)))
            results = pool.imap(_preprocess_job, jobs, chunksize=8)
        try:
            for (i, path), item in zip(todo, results, strict=True):
                self._store(i, item, path)
                if progress is not None:
                    progress(1)
        finally:
            if workers > 1 and len(jobs) >= 2:
                pool.close()
                pool.join()

    def normalization(self, i: int) -> Normalization:
        return Normalization.from_dict(self[i]["normalization"])


def _preprocess_job(job: tuple[str, str, PreprocessConfig, float | None, str]) -> dict[str, Any]:
    """One sample's preprocessing from its files (a process-pool task of ``prefetch``)."""
    mesh_path, traj_path, cfg, scale_mm, name = job
    mesh = load_mesh(Path(mesh_path), check_scale=False)
    program = read_trajectory(Path(traj_path))
    return preprocess_sample(mesh, program, cfg, scale_mm, sample_seed(cfg.seed, name))


def collate_samples(items: list[dict[str, Any]]) -> dict[str, Any]:
    """Pad a list of items into a batch of torch tensors plus explicit lengths."""
    import torch

    b = len(items)
    lam = items[0]["segments"].shape[1] if items[0]["segments"].ndim == 3 else 1
    s_max = max(1, max(len(it["segments"]) for it in items))
    m_max = max(1, max(len(it["poses"]) for it in items))
    segs = np.zeros((b, s_max, lam, 6), np.float32)
    seg_stroke = np.zeros((b, s_max), np.int64)
    poses = np.zeros((b, m_max, 6), np.float32)
    pose_stroke = np.zeros((b, m_max), np.int64)
    for k, it in enumerate(items):
        ns, nm = len(it["segments"]), len(it["poses"])
        if ns:
            segs[k, :ns] = it["segments"]
            seg_stroke[k, :ns] = it["segment_stroke"]
        poses[k, :nm] = it["poses"]
        pose_stroke[k, :nm] = it["pose_stroke"]
    return {
        "points": torch.from_numpy(np.stack([it["points"] for it in items])),
        "segments": torch.from_numpy(segs),
        "num_segments": torch.tensor([len(it["segments"]) for it in items], dtype=torch.long),
        "segment_stroke": torch.from_numpy(seg_stroke),
        "poses": torch.from_numpy(poses),
        "num_poses": torch.tensor([len(it["poses"]) for it in items], dtype=torch.long),
        "pose_stroke": torch.from_numpy(pose_stroke),
        "names": [it["name"] for it in items],
        "categories": [it["category"] for it in items],
        "indices": [it["index"] for it in items],
        "normalizations": [it["normalization"] for it in items],
    }
