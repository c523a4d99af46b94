"""``paintnet demo``: generate → train → predict → join → simulate → export → plan → report,
resumable.

Every stage writes into its own folder under ``out`` and finishes by writing ``.done`` (a small
JSON of what it produced). Running the demo again skips finished stages, and an interrupted
training continues from its last checkpoint, so the demo can be stopped and restarted at any
point without losing work.
"""

from __future__ import annotations

import json
import logging
import shutil
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from paintnet.demo.report import PartRow
from paintnet.io.atomic import atomic_write_text
from paintnet.train.config import TrainConfig, build_config

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class DemoBudget:
    """How much the demo does. As in an experiment's budget
    (:class:`paintnet.experiments.budget.Budget`), the training part is a training preset with
    overrides; the demo sets the category and seed on top."""

    train: TrainConfig
    num_samples: int
    """Parts generated (split into train and test by the generator)."""
    test_parts: int
    """Held-out parts predicted, simulated and reported."""
    plan_parts: int
    """Held-out parts that also go through ``paintnet plan``."""


BUDGETS: dict[str, DemoBudget] = {
    # ≤ 10 min on 2 CPU cores, end to end.
    "default": DemoBudget(build_config("quick"), num_samples=120, test_parts=6, plan_parts=2),
    # Seconds: the test suite runs the whole demo at this budget.
    "tiny": DemoBudget(build_config("tiny", epochs=2), num_samples=5, test_parts=1, plan_parts=1),
}


@dataclass(frozen=True)
class DemoConfig:
    out: str = "paintnet_demo"
    category: str = "cuboids"
    budget: str = "default"
    seed: int = 0
    num_samples: int | None = None
    """Parts to generate (default from the budget)."""
    epochs: int | None = None
    """Training epochs (default: the preset's)."""
    tau: float = 0.15

    def resolved(self) -> DemoBudget:
        """The budget with this demo's ``num_samples`` and ``epochs`` (where given)."""
        b = BUDGETS[self.budget]
        return replace(
            b,
            train=build_config(b.train, epochs=self.epochs),
            num_samples=b.num_samples if self.num_samples is None else self.num_samples,
        )


Progress = Callable[[str], None]


def _stage(out: Path, name: str) -> Path:
    return out / name


def _done(folder: Path) -> dict[str, Any] | None:
    f = folder / ".done"
    if f.is_file():
        try:
            return json.loads(f.read_text())
        except json.JSONDecodeError:
            return None
    return None


def _mark_done(folder: Path, info: dict[str, Any]) -> None:
    atomic_write_text(folder / ".done", json.dumps(info, indent=2, default=str) + "\n")


def stage_data(cfg: DemoConfig, out: Path, say: Progress) -> Path:
    """Generate the synthetic dataset (a dataset root) unless already complete."""
    from paintnet.synth.generate import generate_dataset

    folder = _stage(out, "data")
    if _done(folder):
        say("data: already generated")
        return folder
    n = cfg.resolved().num_samples
    say(f"data: generating {n} synthetic {cfg.category} parts with expert programs")
    cat_dir = folder / cfg.category
    if cat_dir.exists():  # a previous, interrupted generation: start that category again
        shutil.rmtree(cat_dir)
    generate_dataset(folder, cfg.category, n, cfg.seed)
    _mark_done(folder, {"category": cfg.category, "num_samples": n, "seed": cfg.seed})
    return folder


def stage_train(cfg: DemoConfig, data: Path, out: Path, say: Progress) -> Path:
    """Train the budget's preset; resume when a previous run was interrupted."""
    from paintnet.train.loop import resume, train

    run = _stage(out, "run")
    if (run / "summary.json").is_file() and _done(run):
        say("train: already trained")
        return run
    tcfg = build_config(cfg.resolved().train, categories=(cfg.category,), seed=cfg.seed)
    resuming = (run / "last.pt").is_file()
    say(
        f"train: {'resuming' if resuming else 'training'} preset {tcfg.preset!r} "
        f"({tcfg.epochs} epochs) on {cfg.category}"
    )
    if resuming:
        summary = resume(run, data_root=data, progress=True)
    else:
        summary = train(tcfg, data, run, progress=True)
    _mark_done(run, {"summary": summary})
    return run


def _pc(film: np.ndarray, reference: np.ndarray, areas: np.ndarray) -> float:
    from paintnet.sim import paint_coverage

    return float(paint_coverage(film, reference, areas)["pc_percent"])


def _run_config(run_dir: Path) -> TrainConfig:
    """The trained run's TrainConfig (its timing and ruler label the report's numbers)."""
    from paintnet.model.runs import open_checkpoint

    return open_checkpoint(run_dir).config


def _part_pcd(segments_model: np.ndarray, item: dict[str, Any]) -> float:
    from paintnet.losses.pcd import part_pcd

    return float(part_pcd(segments_model.reshape(-1, 6), item["poses"]))


def stage_plan_and_score(
    cfg: DemoConfig, data: Path, run_dir: Path, out: Path, say: Progress
) -> list[PartRow]:
    """Predict, join and raster-plan each held-out part; simulate all against the expert."""
    from paintnet.data.dataset import PaintNetDataset
    from paintnet.io.layout import list_samples
    from paintnet.io.mesh import load_mesh
    from paintnet.io.trajectory import read_trajectory, write_trajectory
    from paintnet.model.runs import load_run
    from paintnet.planners.raster import plan_raster
    from paintnet.predict import (
        joined_program,
        pace_surface,
        predict_loaded_mesh,
        prediction_timing,
        write_prediction,
    )
    from paintnet.program import Timing
    from paintnet.sim import (
        SprayParams,
        film_metrics,
        prepare_surface,
        segments_program,
        simulate_thickness,
    )

    folder = _stage(out, "parts")
    done = _done(folder)
    if done:
        say("plan + simulate: already done")
        return [PartRow(**r) for r in done["parts"]]
    run = load_run(run_dir)
    shipped = _shipped_run(say)
    samples = list_samples(data, cfg.category, "test")[: cfg.resolved().test_parts]
    ds = PaintNetDataset(
        data,
        cfg.category,
        "test",
        run.config.data,
        run.config.dataset_scale_mm,
        names=[s.name for s in samples],
    )
    params = SprayParams()
    results: list[PartRow] = []
    for k, sp in enumerate(ds.samples):
        t0 = time.perf_counter()
        part_dir = folder / sp.name
        mesh = load_mesh(sp.mesh)
        expert = read_trajectory(sp.trajectory)
        pred = predict_loaded_mesh(run, mesh, sp.name)
        pace = pace_surface(mesh)  # as `paintnet predict --join` paces
        joined = joined_program(pred, run, cfg.tau, pace=pace)
        write_prediction(
            part_dir / "predicted", pred, run, join=True, tau=cfg.tau, joined=joined, pace=pace
        )
        raster = plan_raster(mesh)
        write_trajectory(part_dir / "raster" / "trajectory.txt", raster)
        surface = prepare_surface(mesh, params)
        # PC under both timing rules (docs/TRAINING.md). Per-pose: the predictions spray the
        # run's fitted expert time for the part's area (spread over their poses), the expert at its
        # recording interval, the raster at its own constant speed. Constant speed: every
        # program at the gun speed (the films drawn are per-pose).
        programs = {
            "segments": segments_program(pred.segments_mm()),
            "joined": joined,
            "raster": raster,
        }
        timing = prediction_timing(pred, run).timing
        const = Timing.constant_speed(params.gun_speed_mm_s)
        own = {"segments": timing, "joined": timing, "raster": const}
        expert_timing = (
            Timing.per_pose(run.config.data.dt_s) if timing.rule == "per-pose" else const
        )
        ref = simulate_thickness(surface, expert, params, expert_timing)
        films = {k2: simulate_thickness(surface, p, params, own[k2]) for k2, p in programs.items()}

        areas = surface.vertex_areas
        pcs = {k2: _pc(f, ref, areas) for k2, f in films.items()}
        ref_c = (
            ref if expert_timing == const else simulate_thickness(surface, expert, params, const)
        )
        films_c = {
            k2: f if own[k2] == const else simulate_thickness(surface, programs[k2], params, const)
            for k2, f in films.items()
        }
        pcs_c = {k2: _pc(f, ref_c, areas) for k2, f in films_c.items()}
        # Films on the simulator's evaluation surface (the part subdivided to max_edge_mm), saved
        # with that surface so the figures stage draws them without building it again.
        _save_films(part_dir, surface, {"expert": ref, **films})
        absolute = {
            k2: film_metrics(f, surface.vertex_areas, 0.0, params.target_film_um)
            for k2, f in films.items()
        }
        vs_shipped: dict[str, Any] = {}
        if shipped is not None:  # the shipped model on the same part, scored the same way
            pred_s = predict_loaded_mesh(shipped, mesh, sp.name)
            joined_s = joined_program(pred_s, shipped, cfg.tau, pace=pace)
            film_s = simulate_thickness(
                surface, joined_s, params, prediction_timing(pred_s, shipped).timing
            )
            in_demo_space = pred.normalization.poses_to_model(pred_s.segments_mm().reshape(-1, 6))
            vs_shipped = {
                "pcd_shipped": _part_pcd(in_demo_space, ds[k]),
                "pc_joined_shipped": _pc(film_s, ref, areas),
                "target_joined_shipped": film_metrics(film_s, areas, 0.0, params.target_film_um)[
                    "area_above_target_percent"
                ],
                "joined_strokes_shipped": joined_s.num_strokes,
            }
        res = PartRow(
            **vs_shipped,
            name=sp.name,
            pcd=_part_pcd(pred.segments, ds[k]),
            pc_segments=pcs["segments"],
            pc_joined=pcs["joined"],
            pc_raster=pcs["raster"],
            pc_segments_constant_speed=pcs_c["segments"],
            pc_joined_constant_speed=pcs_c["joined"],
            pc_raster_constant_speed=pcs_c["raster"],
            seconds_per_pose=timing.seconds_per_pose,
            painted_joined=absolute["joined"]["painted_area_percent"],
            target_joined=absolute["joined"]["area_above_target_percent"],
            target_raster=absolute["raster"]["area_above_target_percent"],
            expert_strokes=expert.num_strokes,
            predicted_segments=int(pred.segments.shape[0]),
            joined_strokes=joined.num_strokes,
            raster_strokes=raster.num_strokes,
        )
        results.append(res)
        say(
            f"part {k + 1}/{len(ds)} {sp.name}: PCD {res.pcd:.1f}, PC ({timing.label()}) "
            f"segments {res.pc_segments:.1f} %, joined {res.pc_joined:.1f} % "
            f"({res.joined_strokes} strokes, {res.painted_joined:.0f} % of the area painted), "
            f"raster {res.pc_raster:.1f} %; at constant speed {res.pc_segments_constant_speed:.1f} "
            f"/ {res.pc_joined_constant_speed:.1f} / {res.pc_raster_constant_speed:.1f} % "
            f"[{time.perf_counter() - t0:.1f} s]"
        )
    _mark_done(folder, {"parts": [asdict(r) for r in results]})
    return results


def _shipped_run(say: Progress) -> Any:
    """paintnet's default shipped model, to score beside the demo's own; None (said) without."""
    from paintnet.errors import InputError
    from paintnet.model.runs import load_run
    from paintnet.model.shipped import DEFAULT

    try:
        return load_run(DEFAULT)
    except InputError as e:
        say(f"plan + simulate: no shipped model to compare with ({e})")
        return None


def _shipped_summary(parts: list[PartRow]) -> list[str]:
    """One line comparing the demo's model with the shipped one on the same parts (or none)."""
    if not parts or any(r.pcd_shipped is None for r in parts):
        return []
    mean = lambda attr: float(np.mean([getattr(r, attr) for r in parts]))  # noqa: E731
    return [
        f"the shipped model (`paintnet models`, docs/MODELS.md) on the same {len(parts)} parts: "
        f"PCD ×10⁴ {mean('pcd_shipped'):.1f} against the demo model's {mean('pcd'):.1f} (the "
        f"demo run's normalisation); its joined, paced strokes PC {mean('pc_joined_shipped'):.1f} "
        f"% against {mean('pc_joined'):.1f} %, {mean('target_joined_shipped'):.0f} % of the area "
        f"at target against {mean('target_joined'):.0f} %"
    ]


def _save_films(part_dir: Path, surface: Any, films: dict[str, np.ndarray]) -> None:
    """``film_<kind>_um.npy`` per program and ``surface.npz`` (the evaluation mesh), atomically."""
    from paintnet.io.atomic import atomic_open, atomic_save_npy

    for kind, film in films.items():
        atomic_save_npy(part_dir / f"film_{kind}_um.npy", film)
    with atomic_open(part_dir / "surface.npz", "wb") as f:
        np.savez(f, vertices=surface.vertices, faces=surface.faces)


def stage_export(cfg: DemoConfig, out: Path, parts: list[PartRow], say: Progress) -> Path:
    """Export the first held-out part's joined program in every format."""
    from paintnet.export import EXPORTERS, export_programs
    from paintnet.io.trajectory import read_trajectory
    from paintnet.program import read_timing

    folder = _stage(out, "export")
    if _done(folder):
        say("export: already done")
        return folder
    name = parts[0].name
    predicted = out / "parts" / name / "predicted"
    program = read_trajectory(predicted / "trajectory_joined.txt")
    timing = read_timing(predicted / "prediction.json")  # the run's timing, in every format
    files = export_programs(program, folder / name, tuple(EXPORTERS), timing=timing)
    say(f"export: {name} as {', '.join(EXPORTERS)} -> {folder / name}")
    _mark_done(folder, {"part": name, "files": [str(f.relative_to(folder)) for f in files]})
    return folder


def stage_figures(
    cfg: DemoConfig, data: Path, out: Path, parts: list[PartRow], say: Progress
) -> list[tuple[str, Path]]:
    """Pictures: predicted vs expert strokes, and coverage heatmaps, for a few parts."""
    from paintnet.io.layout import sample_paths
    from paintnet.io.mesh import load_mesh
    from paintnet.io.trajectory import read_trajectory
    from paintnet.optional import available
    from paintnet.viz.film import FIGURE_FACES, render_film_png
    from paintnet.viz.png import DEFAULT_VIEWS, render_panels

    folder = _stage(out, "figures")
    done = _done(folder)
    if done:
        say("figures: already drawn")
        return [(c, folder / f) for c, f in done["images"]]
    if not available("matplotlib", "the demo's figures (the report has its tables)"):
        return []
    images: list[tuple[str, str]] = []
    for r in parts[:2]:
        sp = sample_paths(data, cfg.category, r.name)
        mesh = load_mesh(sp.mesh)
        pdir = out / "parts" / r.name
        progs = {
            "expert": read_trajectory(sp.trajectory),
            "predicted segments": read_trajectory(pdir / "predicted" / "trajectory.txt"),
            f"joined (τ={cfg.tau})": read_trajectory(pdir / "predicted" / "trajectory_joined.txt"),
            "raster baseline": read_trajectory(pdir / "raster" / "trajectory.txt"),
        }
        f = f"{r.name}_strokes.png"
        panels = [(caption, prog, None) for caption, prog in progs.items()]
        title = f"{r.name}: expert vs predicted strokes"
        render_panels(
            folder / f, panels, mesh.vertices, mesh.faces, DEFAULT_VIEWS[:2], title, dpi=70
        )
        images.append(
            (f"{r.name}: expert, predicted segments, joined strokes and raster baseline", f)
        )
        with np.load(pdir / "surface.npz") as z:
            vertices, faces = z["vertices"], z["faces"]
        for kind in ("expert", "joined"):
            film = np.load(pdir / f"film_{kind}_um.npy")
            f = f"{r.name}_coverage_{kind}.png"
            title = f"{r.name}: film of the {kind} program (µm)"
            render_film_png(folder / f, vertices, faces, film, title, max_faces=FIGURE_FACES)
            images.append((f"{r.name}: film thickness of the {kind} program", f))
    _mark_done(folder, {"images": images})
    say(f"figures: {len(images)} pictures in {folder}")
    return [(c, folder / f) for c, f in images]


def stage_plan(
    cfg: DemoConfig, data: Path, run_dir: Path, out: Path, say: Progress
) -> list[dict[str, Any]]:
    """``paintnet plan`` on the first held-out parts: the sketch made into a full program."""
    from paintnet.io.layout import list_samples
    from paintnet.io.mesh import load_mesh
    from paintnet.io.trajectory import read_trajectory
    from paintnet.model.runs import load_run
    from paintnet.plan import PlanConfig, plan_part, write_plan
    from paintnet.program import Timing
    from paintnet.sim import SprayParams

    folder = _stage(out, "plan")
    done = _done(folder)
    if done:
        say("plan: already done")
        return done["parts"]
    run = load_run(run_dir)
    n = cfg.resolved().plan_parts
    samples = list_samples(data, cfg.category, "test")[:n]
    pcfg, params = PlanConfig(baseline=False), SprayParams()
    rows: list[dict[str, Any]] = []
    for k, sp in enumerate(samples):
        mesh = load_mesh(sp.mesh)
        expert = read_trajectory(sp.trajectory)
        et = Timing.per_pose(run.config.data.dt_s)
        tag = f"part {k + 1}/{len(samples)}"
        res = plan_part(
            mesh, run, sp.name, pcfg, params, None, expert, et,
            progress=lambda m, tag=tag: say(f"{tag} {m}"),  # type: ignore[misc]
        )  # fmt: skip
        write_plan(
            folder / sp.name, res, pcfg, params, {"mesh": str(sp.mesh)}, report=k == 0, mesh=mesh
        )
        sk, fi = res.metrics["sketch"] or {}, res.metrics["final"]
        rows.append(
            {
                "name": sp.name,
                "sketch_at_target": sk.get("paintable_above_target_percent"),
                "plan_at_target": fi["paintable_above_target_percent"],
                "plan_pc": fi.get("pc_percent"),
                "plan_pc_threshold_um": fi.get("pc_threshold_um"),
                "plan_cv": fi["film_cv"],
                "plan_cycle_s": fi["cycle_time_s"],
                "expert_spray_s": et.spray_time_s(expert),
                "kept_from_sketch": res.info["strokes"]["kept_from_sketch"],
                "added_passes": res.info["strokes"]["added_passes"],
            }
        )
    _mark_done(folder, {"parts": rows})
    return rows


def stage_report(
    cfg: DemoConfig,
    out: Path,
    run_dir: Path,
    parts: list[PartRow],
    images: list[tuple[str, Path]],
    plans: list[dict[str, Any]] | None = None,
) -> tuple[Path, Path]:
    from paintnet.demo.report import Report, write_demo_report
    from paintnet.io.layout import read_split
    from paintnet.sim import SprayParams

    summary = json.loads((run_dir / "summary.json").read_text())
    data = _stage(out, "data")
    n_train, n_test = (len(read_split(data, cfg.category, s, False)) for s in ("train", "test"))
    b = cfg.resolved()
    mean_pc = float(np.mean([r.pc_joined for r in parts]))
    mean_pc_c = float(np.mean([r.pc_joined_constant_speed for r in parts]))
    trained = _run_config(run_dir)
    timing = trained.program_timing()  # the part-independent rule (runs before part scaling)
    rate = trained.spray_s_per_mm2
    timing_label = "per-pose (part-scaled)" if rate is not None else timing.label()
    rep = Report(
        title=f"paintnet demo — {cfg.category}",
        summary=[
            f"{b.num_samples} synthetic parts of the {cfg.category} category "
            f"({n_train} train / {n_test} test), seed {cfg.seed}",
            f"model: PaintNet {trained.model.kind} (λ={trained.data.lambda_points}, overlap "
            f"{trained.data.overlap}), preset {b.train.preset!r}, "
            f"{summary.get('epochs', '?')} epochs, best epoch {summary.get('best_epoch', '?')}, "
            f"{summary.get('seconds', float('nan')):.0f} s of training on {summary.get('device', '?')} "
            f"({summary.get('precision', '?')})",
            f"held-out parts: {len(parts)}; the joined predicted strokes paint "
            f"{np.mean([r.painted_joined for r in parts]):.0f} % of each part's area on average "
            f"({np.mean([r.target_joined for r in parts]):.0f} % at or above the {SprayParams().target_film_um:g} µm "
            f"target film); mean PC of the joined strokes {mean_pc:.1f} % under {timing_label} "
            f"timing, {mean_pc_c:.1f} % at constant speed; PCD ×10⁴ at L = "
            f"{trained.data.traj_points} resampled expert poses",
            "PC (paper §V): share of the surface the expert paints at or above the 10th percentile of "
            "its film that the plan paints as thickly. The synthetic experts lay a very even film, so "
            "that threshold is ~85 % of their mean film and PC is strict; all films come from "
            "paintnet's open spray model, not the paper's proprietary simulator",
            *_shipped_summary(parts),
            *[
                f"paintnet plan on {p['name']}: the sketch's "
                f"{p['sketch_at_target'] or 0:.0f} % of the paintable area at target becomes "
                f"{p['plan_at_target']:.1f} % at {SprayParams().target_film_um:g} µm (film CV "
                f"{p['plan_cv']:.2f}; PC {p['plan_pc'] or 0:.0f} % against the expert's "
                f"{p.get('plan_pc_threshold_um') or float('nan'):.1f} µm threshold, which a level "
                f"film at the target stays below: plan with --target-film-um at that threshold to "
                f"match the expert's film), {p['kept_from_sketch']} strokes kept from the sketch, "
                f"{p['added_passes']} passes added, cycle {p['plan_cycle_s']:.0f} s (expert spray "
                f"{p['expert_spray_s']:.0f} s); report in {out / 'plan' / p['name']}"
                for p in plans or []
            ],
        ],
        rows=parts,
        images=images,
        commands=[
            f"paintnet inspect {out / 'data'}",
            f"paintnet evaluate --checkpoint {run_dir} --data {out / 'data'} --category {cfg.category} --split test --out {out / 'eval'}",
            f"paintnet predict --checkpoint {run_dir} --mesh PART.obj --join --format rapid --out OUT",
            f"paintnet plan --checkpoint {run_dir} --mesh PART.obj --format rapid --out PLAN",
            "paintnet simulate --mesh PART.obj --trajectory OUT/trajectory_joined.txt --reference EXPERT.txt --out SIM",
            "paintnet view --mesh PART.obj --trajectory OUT/trajectory_joined.txt --out view.html",
            "paintnet generate --category windows --out DATA   # then train --preset quick on it",
            "paintnet experiment segments --budget cpu --out EXP",
        ],
        notes=[
            "PC segments: each predicted segment sprayed as its own short stroke in random order, as in "
            "the paper; PC joined: after intra-stroke concatenation and area pacing (the poses "
            "re-spaced along each stroke by the surface each stretch serves, same spray time; "
            "`paintnet predict --join`); PC raster: the classical "
            "plane-slicer baseline (paintnet plan-raster) on the same simulator.",
            "Timing rules (docs/TRAINING.md). per-pose: "
            + (
                f"a predicted program sprays {rate * 1e6:.3g} s × (the part's area / m²)^"
                f"{trained.spray_area_exponent or 1.0:.2f} (the training data's experts' spray "
                "time fitted against part area), shared equally by its "
                f"{trained.output_intervals} pose intervals, so larger parts are sprayed longer"
                if rate is not None
                else f"every predicted pose keeps {timing.seconds_per_pose or float('nan'):.4g} "
                "s, the training data's mean spray time per resampled pose"
            )
            + ", so a short predicted segment moves slowly instead of starving, "
            f"and the expert runs at its {trained.data.dt_s * 1000:g} ms recording "
            "interval; const.: every program, expert included, at the constant "
            f"{SprayParams().gun_speed_mm_s:g} mm/s. The raster program runs at its own constant "
            "speed in both (its PC at constant speed is in parts/.done).",
            f"Exported programs of {parts[0].name} (every format) are in {out / 'export'}.",
        ],
    )
    from paintnet.demo.report import part_view
    from paintnet.io.layout import list_samples

    sp = next(s for s in list_samples(data, cfg.category, "test") if s.name == parts[0].name)
    rep.view = part_view(out / "parts" / sp.name, sp.mesh, sp.trajectory, trained.data.dt_s)
    rep.view_caption = (
        f"{sp.name}: the joined prediction lays its film along the program as the time slider "
        "plays (the simulator's deposits); the raster baseline and the expert are layers."
    )
    return write_demo_report(rep, out)


STAGES = ("data", "train", "plan + simulate", "export", "figures", "plan", "report")


def run_demo(cfg: DemoConfig, say: Progress | None = None) -> dict[str, Any]:
    """Run (or continue) the demo in ``cfg.out``; returns where everything is."""
    if cfg.budget not in BUDGETS:
        raise ValueError(f"unknown budget {cfg.budget!r}; expected one of {sorted(BUDGETS)}")
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()

    def step(k: int, msg: str) -> None:
        line = f"[{k}/{len(STAGES)} {time.perf_counter() - t0:5.0f} s] {msg}"
        (say or log.info)(line)

    data = stage_data(cfg, out, lambda m: step(1, m))
    run = stage_train(cfg, data, out, lambda m: step(2, m))
    parts = stage_plan_and_score(cfg, data, run, out, lambda m: step(3, m))
    stage_export(cfg, out, parts, lambda m: step(4, m))
    images = stage_figures(cfg, data, out, parts, lambda m: step(5, m))
    plans = stage_plan(cfg, data, run, out, lambda m: step(6, m))
    md, page = stage_report(cfg, out, run, parts, images, plans)
    step(7, f"report: {page} and {md}")
    return {
        "out": str(out),
        "report_html": str(page),
        "report_md": str(md),
        "parts": [asdict(p) for p in parts],
        "seconds": time.perf_counter() - t0,
    }
