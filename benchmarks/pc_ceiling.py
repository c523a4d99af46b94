"""How much PC a perfect model could get, and how fast it falls with pose error (issue 12).

    python benchmarks/pc_ceiling.py --checkpoint RUN --data ROOT [--max-parts 20] \
        [--noise-mm 0,10,20,45] [--seed 0]

For the first ``--max-parts`` test parts it scores, exactly as ``paintnet evaluate --join tau``
scores a prediction (the run's per-pose part-scaled spray time, the expert per pose at its
recorded interval, the open simulator's PC):

* the **training targets** themselves — each part's ground-truth λ-segments as the run's data
  config cuts them — as if a network had predicted them exactly, then with independent Gaussian
  noise of σ mm added to every deposit point (directions untouched): PCD (×10⁴, the run's L) and
  PC of the segments and of the τ-joined strokes;
* the **run's own prediction**: joined; joined then put back on the part by the plan's refine
  stage (``paintnet.plan.refine``: resampled, smoothed, snapped, no pass added, same spray time);
  and joined then paced by area (``paintnet.postprocess.pace``, what ``predict --join`` writes
  for a mesh).

So a PC target can be read against the protocol's ceiling, and a PCD against the PC it buys.
Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from paintnet.data.dataset import PaintNetDataset
from paintnet.eval.evaluate import pc_timings
from paintnet.geometry.normalize import Normalization
from paintnet.io.mesh import load_mesh
from paintnet.io.trajectory import read_trajectory
from paintnet.losses.pcd import part_pcd
from paintnet.model.samples import load_samples
from paintnet.plan.clearance import PoseCheck
from paintnet.plan.pipeline import PlanConfig
from paintnet.plan.refine import refine_program
from paintnet.predict import Prediction, infer_batches, joined_program, load_run, pace_surface
from paintnet.program import Program, Timing
from paintnet.sim import (
    SprayParams,
    evaluate_coverage,
    paintable_mask,
    prepare_surface,
    segments_program,
)


def _pc(part: _Part, program: Program) -> float:
    """PC of ``program`` run for the part's spray time spread evenly over its pose intervals."""
    intervals = sum(max(len(s) - 1, 0) for s in program.strokes())
    timing = Timing.per_pose(part.spray_s / intervals)
    metrics = evaluate_coverage(
        part.surface, program, part.reference, part.spray, timing, part.reference_timing
    )
    return float(metrics["pc_percent"])


@dataclass
class _Part:
    """One test part with everything scoring a program on it needs."""

    name: str
    norm: Normalization
    mesh: Any
    surface: Any
    spray: SprayParams
    reference: Program
    reference_timing: Timing
    spray_s: float
    gt: np.ndarray


def _score(part: _Part, segs: np.ndarray, run: Any, refine: bool = False) -> dict[str, float]:
    """PCD and PC (segments, τ-joined, and with ``refine`` joined + surface-true) of ``segs``."""
    pred = Prediction(segs, part.norm, "mesh", "mesh-vertex-mean", part.name)
    joined = joined_program(pred, run, 0.15, "tau")
    vals = {
        "pcd": part_pcd(segs.reshape(-1, 6), part.gt),
        "pc_segments": _pc(part, segments_program(part.norm.poses_from_model(segs))),
        "pc_joined": _pc(part, joined),
        "strokes": float(joined.num_strokes),
    }
    if refine:
        plan, standoff = PlanConfig(), part.spray.standoff_mm
        paint = paintable_mask(part.surface, standoff)
        check = PoseCheck(
            part.surface, part.mesh, standoff, plan.clearance, plan.refine.max_tilt_deg
        )
        refined, _, _ = refine_program(
            joined, part.mesh, part.surface, paint, standoff, plan.refine, None, check
        )
        vals["pc_refined"] = _pc(part, refined)
        paced = joined_program(pred, run, 0.15, "tau", pace_surface(part.mesh))
        vals["pc_paced"] = _pc(part, paced)
    return vals


def measure(
    checkpoint: str, data: str, max_parts: int, noise_mm: list[float], seed: int
) -> tuple[dict[str, dict[str, list[float]]], int]:
    """Per row label, per figure, the values of every part; and the number of parts."""
    run = load_run(checkpoint, "cpu", "auto")
    cfg = run.config
    ds = PaintNetDataset(data, list(cfg.categories), "test", cfg.data, cfg.dataset_scale_mm)
    n = min(len(ds), max_parts)
    samples = load_samples(ds, list(range(n)), cfg.model)
    spray = SprayParams()
    rng = np.random.default_rng(seed)
    rows: dict[str, dict[str, list[float]]] = {}

    def add(label: str, vals: dict[str, float]) -> None:
        for k, v in vals.items():
            rows.setdefault(label, {}).setdefault(k, []).append(v)

    t0 = time.perf_counter()
    for out in infer_batches(run.model, samples, run.device, run.precision):
        predicted = out.output.cpu().numpy()
        for j, i in enumerate(out.indices):
            item, paths = samples.items[i], ds.samples[i]
            area = float(item["area_mm2"])
            mesh = load_mesh(paths.mesh, check_scale=False)
            part = _Part(
                item["name"],
                Normalization.from_dict(item["normalization"]),
                mesh,
                prepare_surface(mesh, spray),
                spray,
                read_trajectory(paths.trajectory),
                pc_timings(cfg, area_mm2=area)["pc_percent"][1],
                float(cfg.part_timing(area).spray_time_s),
                np.asarray(item["poses"], dtype=np.float64),
            )
            targets = np.asarray(item["segments"], dtype=np.float64)
            for sigma in noise_mm:
                segs = targets.copy()
                if sigma > 0:
                    scale = sigma / part.norm.scale_mm
                    segs[..., :3] += rng.normal(0.0, scale, segs[..., :3].shape)
                add(f"targets, σ {sigma:g} mm", _score(part, segs, run))
            add("the run's prediction", _score(part, predicted[j].astype(np.float64), run, True))
            print(f"{i + 1}/{n} {part.name} ({time.perf_counter() - t0:.0f} s)", flush=True)
    return rows, n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--checkpoint", required=True, help="trained run (its data config, timing)")
    ap.add_argument("--data", required=True, help="dataset root with the run's categories")
    ap.add_argument("--max-parts", type=int, default=20, help="first N test parts")
    ap.add_argument("--noise-mm", default="0,10,20,45", help="comma-separated σ (mm)")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    noise = [float(s) for s in a.noise_mm.split(",") if s.strip()]
    if a.max_parts < 1 or any(not np.isfinite(s) or s < 0 for s in noise):
        raise SystemExit("--max-parts must be >= 1 and every --noise-mm a finite value >= 0")
    rows, n = measure(a.checkpoint, a.data, a.max_parts, noise, a.seed)
    print(f"\n{n} test parts; PC per-pose, part-scaled spray time; PCD x1e4 at the run's L\n")
    print(
        "| program | PCD | PC segments | PC joined (τ 0.15) | PC joined + refine | "
        "PC joined + area pacing | strokes |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|")
    for label, v in rows.items():
        refined, paced = (
            f"{np.mean(v[k]):.1f} %" if k in v else "—" for k in ("pc_refined", "pc_paced")
        )
        print(
            f"| {label} | {np.mean(v['pcd']):.1f} | {np.mean(v['pc_segments']):.1f} % | "
            f"{np.mean(v['pc_joined']):.1f} % | {refined} | {paced} | {np.mean(v['strokes']):.1f} |"
        )


if __name__ == "__main__":
    main()
