"""The shared machinery of every study: where runs live, training once, scoring predictions.

:class:`Experiment` holds the output folder, the budget, the data root and the category map. Its
methods are what a study calls:

* :meth:`Experiment.train` trains a :class:`~paintnet.experiments.runs.RunSpec` into
  ``OUT/runs/<key>`` unless that run is already done (resumable, shared between studies);
* :meth:`Experiment.evaluate` returns the test metrics of a run on one category (PCD and PC of
  the disconnected segments, as in Tables III/IV), cached as JSON in the run folder;
* :meth:`Experiment.predictions` returns a run's predicted segments for the test parts;
* :meth:`Experiment.coverage` scores any program on a test part against its expert program with
  the open simulator, reusing the part's surface and expert film across programs.

Training, evaluation and prediction are library calls in-process (no subprocess per run, so the
many small CPU runs of a study do not pay for interpreter start-up each time); evaluation goes
through :func:`paintnet.predict.infer_batches`, the inference path of ``paintnet evaluate``.
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from paintnet.experiments.budget import Budget
from paintnet.experiments.data import make_view, subset_names
from paintnet.experiments.runs import RunSpec, pred_poses_for
from paintnet.geometry.normalize import Normalization
from paintnet.io.atomic import atomic_write_text
from paintnet.io.layout import read_split, sample_paths
from paintnet.predict import Prediction
from paintnet.program import Program

if TYPE_CHECKING:
    from paintnet.train.config import TrainConfig

log = logging.getLogger(__name__)


@dataclass
class Experiment:
    """One experiment invocation: ``out_dir``, ``budget``, ``data_root`` and category folders."""

    out_dir: Path
    budget: Budget
    data_root: Path
    folders: dict[str, str]
    """Paper category name -> dataset folder (``cuboids`` -> ``cuboids`` or ``cuboids-v1``)."""
    device: str = "auto"
    timings: dict[str, float] = field(default_factory=dict)
    _judges: dict[Any, Any] = field(default_factory=dict)

    @property
    def runs_dir(self) -> Path:
        """``OUT/runs/<budget>-<fingerprint>``: runs of another budget are never reused."""
        return self.out_dir / "runs" / f"{self.budget.name}-{self.budget.fingerprint()}"

    def run_dir(self, spec: RunSpec) -> Path:
        return self.runs_dir / spec.key()

    def is_done(self, spec: RunSpec) -> bool:
        return (self.run_dir(spec) / "done.json").is_file()

    def has(self, category: str) -> bool:
        return category in self.folders

    def folder(self, category: str) -> str:
        return self.folders[category]

    def spec(self, categories: list[str] | tuple[str, ...] | str, **kw: Any) -> RunSpec:
        """A run on ``categories`` with the budget's L, epochs and seed (``kw`` overrides)."""
        cats = (categories,) if isinstance(categories, str) else tuple(categories)
        if "traj_points" not in kw:
            kw["traj_points"] = (
                self.budget.traj_points_for(cats[0])
                if len(cats) == 1
                else self.budget.joint_traj_points
            )
        kw.setdefault("epochs", self.budget.epochs)
        kw.setdefault("seed", self.budget.seed)
        return RunSpec(categories=cats, **kw)

    # ---------------------------------------------------------------- data
    def train_root(self, spec: RunSpec) -> Path:
        """The data root a run trains on (a seeded subset view when ``train_fraction < 1``)."""
        if spec.train_fraction >= 1:
            return self.data_root
        splits: dict[str, dict[str, list[str]]] = {}
        for cat in spec.categories:
            f = self.folder(cat)
            names = read_split(self.data_root, f, "train")
            splits[f] = {
                "train": subset_names(names, spec.train_fraction, spec.subset_seed),
                "test": read_split(self.data_root, f, "test"),
            }
        tag = f"f{spec.train_fraction:g}-r{spec.subset_seed}-" + "+".join(spec.categories)
        return make_view(self.out_dir / "views" / tag, self.data_root, splits)

    def category_scale_mm(self, category: str) -> float:
        """The per-dataset scale of ``category`` alone (its train split; paper constants for the
        real PaintNet folders): the common ruler of PCD across models."""
        key = f"scale:{category}"
        if key not in self._judges:
            from paintnet.data.dataset import dataset_scale_mm

            self._judges[key] = dataset_scale_mm(self.data_root, [self.folder(category)])
        return float(self._judges[key])

    def test_names(self, category: str) -> list[str]:
        return read_split(self.data_root, self.folder(category), "test")

    # ---------------------------------------------------------------- training
    def train(self, spec: RunSpec) -> Path:
        """Train ``spec`` (and, first, the run it fine-tunes from) unless it is done."""
        run = self.run_dir(spec)
        if self.is_done(spec):
            log.info("run %s already done, skipping", run.name)
            return run
        init = self.train(spec.init_from) if spec.init_from is not None else None
        run.mkdir(parents=True, exist_ok=True)
        atomic_write_text(run / "spec.json", json.dumps(spec.identity(), indent=2) + "\n")
        log.info("training %s (%d epochs)", run.name, spec.epochs)
        t0 = time.perf_counter()
        self._train_run(spec, self.train_root(spec), run, init)
        wall = time.perf_counter() - t0
        self.timings[spec.key()] = wall
        atomic_write_text(run / "done.json", json.dumps({"train_wall_s": wall}) + "\n")
        return run

    def train_wall_s(self, spec: RunSpec) -> float | None:
        path = self.run_dir(spec) / "done.json"
        if not path.is_file():
            return None
        return float(json.loads(path.read_text(encoding="utf-8")).get("train_wall_s", float("nan")))

    def train_config(self, spec: RunSpec, init: Path | None = None) -> TrainConfig:
        """The :class:`TrainConfig` of ``spec`` under the experiment's budget."""
        from paintnet.train.config import build_config

        b = self.budget
        over: dict[str, Any] = {
            "categories": tuple(self.folder(c) for c in spec.categories),
            "traj_points": spec.traj_points,
            "lambda_points": spec.lambda_points,
            "overlap": spec.overlap,
            "epochs": spec.epochs,
            "lr_step_size": max(1, round(spec.epochs / 3)),
            "alpha": 0.5 if spec.attraction else 0.0,
            "eval_every": max(1, min(100, spec.epochs // 4)),  # the authors validate every 100
            "seed": spec.seed,
            "device": self.device,
            "init_from": str(init) if init is not None else None,
            "head_init": b.train.head_init if spec.kind == "segments" else "default",
        }
        if spec.kind == "multipath":
            over["kind"] = "multipath"
            over["num_strokes"] = int(spec.num_segments or b.multipath_strokes)
        else:
            over["pred_poses"] = pred_poses_for(spec)
        return build_config(b.train, **over)

    def _train_run(self, spec: RunSpec, data_root: Path, run_dir: Path, init: Path | None) -> None:
        """Train ``spec`` on ``data_root`` into ``run_dir``; a partial run (``last.pt``) resumes."""
        from paintnet.model.checkpoint import LAST
        from paintnet.train.loop import resume, train

        if (run_dir / LAST).is_file():
            log.info("resuming %s", run_dir.name)
            resume(run_dir, data_root=data_root)
            return
        train(self.train_config(spec, init), data_root, run_dir)

    # ---------------------------------------------------------------- evaluation
    def evaluate(self, spec: RunSpec, category: str) -> dict[str, Any]:
        """Test metrics of ``spec`` on ``category``: ``{"pcd", "pc_percent", "parts": [...]}``."""
        run = self.train(spec)
        path = run / f"eval-{self.folder(category)}" / "summary.json"
        if path.is_file():
            return json.loads(path.read_text(encoding="utf-8"))
        summary = self._evaluate_run(run, category, path.parent)
        atomic_write_text(path, json.dumps(summary, indent=2, default=float) + "\n")
        return summary

    def predictions(self, spec: RunSpec, category: str) -> list[Prediction]:
        """Predicted normalised segments of ``spec`` for the test parts of ``category``."""
        self.evaluate(spec, category)
        path = self.run_dir(spec) / f"eval-{self.folder(category)}" / "segments.npz"
        if not path.is_file():  # evaluated by an older version: evaluate again
            (path.parent / "summary.json").unlink(missing_ok=True)
            self.evaluate(spec, category)
        return load_predictions(path)

    def _evaluate_run(self, run_dir: Path, category: str, out_dir: Path) -> dict[str, Any]:
        """PCD and PC of ``run_dir`` on the test parts of ``category``; saves the predictions.

        PCD is that of ``paintnet evaluate`` (the run's own preprocessing); ``pcd_common`` is the
        same in the category's own per-dataset normalisation, so that models trained with another
        scale (joint, fine-tuned) are compared on one ruler: positions scale by s_run / s_ref.
        PC executes every predicted segment as its own stroke in the open simulator against the
        expert program (:meth:`coverage`).
        """
        import torch

        from paintnet.data.dataset import PaintNetDataset
        from paintnet.losses.pcd import batch_pcd
        from paintnet.model.runs import load_run
        from paintnet.model.samples import load_samples
        from paintnet.predict import infer_batches
        from paintnet.sim import segments_program

        run = load_run(run_dir, device=self.device, precision=self.budget.train.precision)
        cfg = run.config
        ds = PaintNetDataset(
            self.data_root, [self.folder(category)], "test", cfg.data, cfg.dataset_scale_mm
        )
        n = len(ds) if self.budget.max_test is None else min(len(ds), self.budget.max_test)
        samples = load_samples(ds, list(range(n)), cfg.model)
        run_scale = cfg.dataset_scale_mm if cfg.data.normalization == "per-dataset" else None
        ratio = run_scale / self.category_scale_mm(category) if run_scale else 1.0
        xyz = torch.tensor([ratio] * 3 + [1.0] * 3, device=run.device)
        parts: list[dict[str, Any]] = []
        preds: list[Prediction] = []
        for out in infer_batches(run.model, samples, run.device, run.precision):
            b = out.batch
            pcd_c = batch_pcd(out.output * xyz, b["poses"] * xyz, b["num_poses"]).tolist()
            arr = out.output.cpu().numpy()
            for j, i in enumerate(out.indices):
                item = samples.items[i]
                norm = Normalization.from_dict(item["normalization"])
                preds.append(Prediction(arr[j], norm, "mesh", "mesh-vertex-mean", item["name"]))
                program = segments_program(norm.poses_from_model(arr[j].astype(np.float64)))
                pc = self.coverage(category, item["name"], program)
                parts.append(
                    {
                        "name": item["name"],
                        "pcd": float(out.pcd[j]),
                        "pcd_common": float(pcd_c[j]),
                        "pc_percent": pc,
                    }
                )
        save_predictions(out_dir / "segments.npz", preds)
        return {
            "pcd": _mean(parts, "pcd"),
            "pcd_common": _mean(parts, "pcd_common"),
            "pc_percent": _mean(parts, "pc_percent"),
            "common_scale_mm": cfg.dataset_scale_mm / ratio if cfg.dataset_scale_mm else None,
            "parts": parts,
            "checkpoint": run.checkpoint,
            "epoch": run.epoch,
            "dataset_scale_mm": cfg.dataset_scale_mm,
            "k_star": cfg.model.output_shape[0],
            "poses_per_item": cfg.model.output_shape[1],
            "train_parts": _train_parts(run_dir),
        }

    # ---------------------------------------------------------------- coverage
    def coverage(self, category: str, name: str, program: Program) -> float:
        """PC (%) of ``program`` (mm) on test part ``name`` relative to its expert program."""
        from paintnet.sim import paint_coverage, simulate_thickness

        surface, ref, params = self._judge(category, name)
        film = simulate_thickness(surface, program, params)
        pc = paint_coverage(film, ref, surface.vertex_areas, params.pc_percentile)
        return float(pc["pc_percent"])

    def expert_program(self, category: str, name: str) -> Program:
        from paintnet.io.trajectory import read_trajectory

        return read_trajectory(sample_paths(self.data_root, self.folder(category), name).trajectory)

    def _judge(self, category: str, name: str) -> tuple[Any, np.ndarray, Any]:
        key = (category, name)
        if key not in self._judges:
            from paintnet.io.mesh import load_mesh
            from paintnet.sim import prepare_surface, simulate_thickness

            params = self.budget.spray_params()
            sp = sample_paths(self.data_root, self.folder(category), name)
            surface = prepare_surface(load_mesh(sp.mesh, check_scale=False), params)
            ref = simulate_thickness(surface, self.expert_program(category, name), params)
            self._judges[key] = (surface, ref, params)
        return self._judges[key]

    def mesh(self, category: str, name: str):
        from paintnet.io.mesh import load_mesh

        return load_mesh(
            sample_paths(self.data_root, self.folder(category), name).mesh, check_scale=False
        )


def _mean(parts: list[dict[str, Any]], key: str) -> float | None:
    return float(np.mean([p[key] for p in parts])) if parts else None


def _train_parts(run_dir: Path) -> int | None:
    path = run_dir / "splits.json"
    if not path.is_file():
        return None
    return len(json.loads(path.read_text(encoding="utf-8"))["train"])


def save_predictions(path: Path, preds: list[Prediction]) -> None:
    """Save test-part predictions (normalised segments + normalisation) as one ``.npz``."""
    from paintnet.io.atomic import atomic_open

    path.parent.mkdir(parents=True, exist_ok=True)
    meta = json.dumps([{"name": p.name, "norm": p.normalization.to_dict()} for p in preds])
    with atomic_open(path, "wb") as f:
        arrays = {f"seg_{i}": p.segments for i, p in enumerate(preds)}
        np.savez(f, meta=np.asarray(meta), **arrays)  # type: ignore[arg-type]


def load_predictions(path: Path) -> list[Prediction]:
    """The predictions :func:`save_predictions` wrote."""
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(str(z["meta"]))
        return [
            Prediction(
                z[f"seg_{i}"],
                Normalization.from_dict(m["norm"]),
                "mesh",
                "mesh-vertex-mean",
                m["name"],
            )
            for i, m in enumerate(meta)
        ]
