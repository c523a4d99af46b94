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

The calls into the trainer, evaluator and predictor are in :mod:`paintnet.experiments.backend`.
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from paintnet.experiments import backend
from paintnet.experiments.budget import Budget
from paintnet.experiments.data import make_view, subset_names
from paintnet.experiments.runs import RunSpec
from paintnet.io.atomic import atomic_write_text
from paintnet.io.layout import read_split, sample_paths
from paintnet.program import Program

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
        backend.train(self, spec, self.train_root(spec), run, init)
        wall = time.perf_counter() - t0
        self.timings[spec.key()] = wall
        atomic_write_text(run / "done.json", json.dumps({"train_wall_s": wall}) + "\n")
        return run

    def train_wall_s(self, spec: RunSpec) -> float | None:
        path = self.run_dir(spec) / "done.json"
        if not path.is_file():
            return None
        return float(json.loads(path.read_text(encoding="utf-8")).get("train_wall_s", float("nan")))

    # ---------------------------------------------------------------- evaluation
    def evaluate(self, spec: RunSpec, category: str) -> dict[str, Any]:
        """Test metrics of ``spec`` on ``category``: ``{"pcd", "pc_percent", "parts": [...]}``."""
        run = self.train(spec)
        path = run / f"eval-{self.folder(category)}" / "summary.json"
        if path.is_file():
            return json.loads(path.read_text(encoding="utf-8"))
        summary = backend.evaluate(self, spec, run, category, path.parent)
        atomic_write_text(path, json.dumps(summary, indent=2, default=float) + "\n")
        return summary

    def predictions(self, spec: RunSpec, category: str) -> list[backend.Prediction]:
        """Predicted normalised segments of ``spec`` for the test parts of ``category``."""
        self.evaluate(spec, category)
        path = self.run_dir(spec) / f"eval-{self.folder(category)}" / "segments.npz"
        if not path.is_file():  # evaluated by an older version: evaluate again
            (path.parent / "summary.json").unlink(missing_ok=True)
            self.evaluate(spec, category)
        return backend.load_predictions(path)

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

    def mesh(self, category: str, name: str):  # noqa: ANN201
        from paintnet.io.mesh import load_mesh

        return load_mesh(sample_paths(self.data_root, self.folder(category), name).mesh,
                         check_scale=False)
