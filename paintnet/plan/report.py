"""Writing a plan: ``trajectory.txt``, ``plan.json``, ``report.html`` and requested exports.

``plan.json`` holds ``sketch`` and ``final`` — the simulator's metrics (the keys of
``paintnet simulate``'s ``report.json`` ``metrics``, plus ``cycle_time_s``, ``air_time_s`` and
``strokes``) of the joined prediction (constant gun speed) and of the final program — the raster
baseline's (``raster``) when it ran, the strokes, the added passes, seconds per stage, the spray
parameters and, under the top-level ``timing``, the program's :class:`~paintnet.program.Timing`
(the sidecar contract), so ``paintnet simulate --trajectory DIR/trajectory.txt --timing-from
DIR/plan.json`` replays it. ``style`` says how much of the plan is its sketch
(:mod:`paintnet.plan.style`). ``report.html`` is one self-contained page: the figures, the
interactive 3-D view (:func:`plan_view`; three.js inlined) and the pictures (inlined PNGs).
"""

from __future__ import annotations

import base64
import html
import json
import logging
import math
from pathlib import Path
from typing import Any

import numpy as np

from paintnet.io.atomic import atomic_write_text

log = logging.getLogger(__name__)


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        return None if not math.isfinite(float(x)) else float(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def pose_origins(result: Any) -> np.ndarray:
    """``(N,)`` bool per final pose: from the (edited) sketch. The result's own
    ``pose_from_sketch`` where it has one, else every pose of a stroke not added by completion."""
    own = getattr(result, "pose_from_sketch", None)
    if own is not None:
        return np.asarray(own, dtype=bool)
    return ~np.asarray(result.added, dtype=bool)[result.program.stroke_index]


def part_vertices(result: Any, mesh: Any = None) -> np.ndarray | None:
    """The part's own vertices (the PCD's normalisation): the mesh's, or the evaluation
    surface's record of them (``Surface.mesh_vertices``: also a reduced surface's)."""
    if mesh is not None:
        return np.asarray(mesh.vertices, dtype=np.float64)
    s = result.surface
    return None if s is None else np.asarray(s.mesh_vertices, dtype=np.float64)


def style_block(result: Any, mesh: Any = None) -> dict[str, Any] | None:
    """``plan.json`` ``style`` (:func:`paintnet.plan.style.style_figures`) at the run's L (its
    ``traj_points``; 1000 for a given sketch); None without the part's vertices."""
    from paintnet.plan.style import PCD_NUM_POSES, style_figures

    v = part_vertices(result, mesh)
    if v is None:
        return None
    n = int(result.info.get("pcd_num_poses") or PCD_NUM_POSES)
    return style_figures(
        result.program, result.timing, result.sketch, pose_origins(result), v, num_poses=n
    )


def plan_json(
    result: Any,
    cfg: Any,
    params: Any,
    inputs: dict[str, str],
    mesh: Any = None,
    seconds: bool = True,
) -> dict[str, Any]:
    """The ``plan.json`` payload of a :class:`~paintnet.plan.pipeline.PlanResult`; ``seconds``
    False: ``"seconds": null`` (a catalogue's part files do not depend on the run)."""
    prog = result.program
    lengths = prog.stroke_path_lengths_mm()
    speeds = np.split(
        np.asarray(result.timing.pose_speeds_mm_s, dtype=np.float64),
        np.cumsum(prog.stroke_lengths)[:-1],
    )
    strokes = [
        {
            "stroke": k,
            "poses": int(n),
            "length_mm": float(lengths[k]),
            **_speed_range(speeds[k]),
            "added": bool(result.added[k]),
            "sketch_stroke": int(result.source_ids[k]),
        }
        for k, n in enumerate(prog.stroke_lengths)
    ]
    return _jsonable(
        {
            "name": result.info.get("name"),
            "sketch": result.metrics.get("sketch"),
            "final": result.metrics["final"],
            "raster": result.metrics.get("raster"),
            "keep_out": result.metrics.get("keep_out"),
            "uneven": result.metrics.get("uneven"),
            "stages": result.metrics.get("stages"),
            "style": style_block(result, mesh),
            "surface": result.surface.describe() if result.surface is not None else None,
            "cycle_time_s": result.metrics["final"]["cycle_time_s"],
            "spray_time_s": result.timing.spray_time_s(prog),
            "air_time_s": result.timing.air_time_s(prog),
            "added_passes": int(result.added.sum()),
            "strokes": strokes,
            "counts": result.info.get("strokes"),
            "refine": result.info.get("refine"),
            "complete": result.info.get("complete"),
            "reach": result.info.get("reach"),
            "robot_cycle_time_s": result.info.get("robot_cycle_time_s"),
            "cell_rounds": result.info.get("cell_rounds"),
            "cell_slowed_intervals": result.info.get("cell_slowed_intervals"),
            "seconds": result.seconds if seconds else None,
            "config": cfg.to_dict(),
            "params": params.to_dict(),
            "inputs": inputs,
            "files": {"trajectory": "trajectory.txt", "report": "report.html"},
            "timing": result.timing.to_dict(),
        }
    )


def write_plan(
    out_dir: str | Path,
    result: Any,
    cfg: Any,
    params: Any,
    inputs: dict[str, str],
    formats: tuple[str, ...] = (),
    export_options: dict[str, Any] | None = None,
    report: bool = True,
    mesh: Any = None,
    seconds: bool = True,
) -> dict[str, Any]:
    """Write every output of a plan into ``out_dir``; returns the ``plan.json`` dict.
    ``seconds`` False leaves the wall-clock seconds per stage out of ``plan.json`` and
    ``report.html`` (:mod:`paintnet.plan.batch`)."""
    from dataclasses import replace

    from paintnet.io.trajectory import write_trajectory

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_trajectory(out / "trajectory.txt", result.program)
    payload = plan_json(
        result, cfg, replace(params, target_film_um=cfg.target_film_um), inputs, mesh, seconds
    )
    if formats:
        from paintnet.export import export_programs

        opts = dict(export_options or {})
        opts.setdefault("timing", result.timing)  # per-stroke speeds into every format
        files = export_programs(result.program, out / "export", formats, **opts)
        payload["files"]["exports"] = [str(f.relative_to(out)) for f in files]
    from paintnet.optional import available

    if (
        report
        and mesh is not None
        and available("matplotlib", "report.html (plan.json has it all)")
    ):
        payload["files"]["report"] = "report.html"
        write_html(out / "report.html", result, payload, mesh, params)
    else:
        payload["files"]["report"] = None
    atomic_write_text(out / "plan.json", json.dumps(payload, indent=2) + "\n")
    return payload


def _png_b64(path: Path) -> str:
    return base64.b64encode(path.read_bytes()).decode("ascii")


def _fmt(v: Any, spec: str = "{:.1f}") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    return spec.format(v)


ROWS = (
    ("paintable area at ≥ target (%)", "paintable_above_target_percent", "{:.2f}"),
    ("area at ≥ target (%)", "area_above_target_percent", "{:.2f}"),
    ("PC vs expert (%)", "pc_percent", "{:.1f}"),
    ("mean film (µm)", "mean_film_um", "{:.1f}"),
    ("film CV", "film_cv", "{:.3f}"),
    ("overspray (%)", "overspray_percent", "{:.1f}"),
    ("spray time (s)", "spray_time_s", "{:.1f}"),
    ("cycle time (s)", "cycle_time_s", "{:.1f}"),
    ("strokes", "strokes", "{:d}"),
)


def _style_table(style: dict[str, Any] | None) -> str:
    """The ``style`` block as a small table: how much of the plan is its sketch."""
    if not style:
        return ""
    share = style.get("sketch_time_share")
    st = style.get("strokes") or {}
    rows = (
        ("spray time on sketch strokes (%)", _fmt(None if share is None else 100 * share)),
        (f"PCD to the sketch (×10⁴, L = {style.get('pcd_num_poses')})",
         _fmt(style.get("pcd_to_sketch"), "{:.2f}")),
        ("strokes of the sketch alone", _fmt(st.get("sketch"), "{:d}")),
        ("sketch strokes joined with added passes", _fmt(st.get("sketch_and_added"), "{:d}")),
        ("strokes added", _fmt(st.get("added"), "{:d}")),
        ("strokes in all", _fmt(st.get("total"), "{:d}")),
    )  # fmt: skip
    body = "".join(f"<tr><td>{html.escape(k)}</td><td>{v}</td></tr>" for k, v in rows)
    rule = html.escape(str(style.get("pcd_rule", "")))
    return (
        "<table><caption style='caption-side:bottom;font-size:small;text-align:left;"
        f"max-width:28em'>{rule}</caption><tr><th>style</th><th>plan</th></tr>{body}</table>"
    )


def plan_view(
    result: Any, payload: dict[str, Any], mesh: Any, params: Any = None
) -> dict[str, Any]:
    """The interactive view's data (:func:`paintnet.viz.view3d.build_view`): the plan laying
    its film along the program, the sketch and the raster baseline as layers with their films,
    the keep-out zones of ``inputs.keep_out``."""
    from dataclasses import replace

    from paintnet.program import Timing
    from paintnet.sim import SprayParams
    from paintnet.viz.view3d import Layer, build_view, keep_out_view

    target = payload["params"]["target_film_um"]
    params = replace(params or SprayParams(), target_film_um=target)
    air = (payload.get("config") or {}).get("air_speed_mm_s") or result.timing.air_speed_mm_s
    const = Timing.constant_speed(params.gun_speed_mm_s, air)
    films = result.films
    layers = [Layer("plan", result.program, result.timing, films.get("final"), play=True)]
    if result.sketch.num_strokes:
        layers.append(Layer("sketch", result.sketch, const, films.get("sketch"), visible=False))
    if result.baseline is not None and result.baseline.num_poses:
        layers.append(Layer("raster", result.baseline, const, films.get("raster"), visible=False))
    ko = None
    ko_path = (payload.get("inputs") or {}).get("keep_out")
    if ko_path:
        from paintnet.errors import InputError
        from paintnet.plan.keepout import load_keepout

        try:
            ko = keep_out_view(load_keepout(ko_path, len(mesh.faces)), mesh)
        except InputError as e:  # the zones were read at the start; say so and draw none
            log.warning("report.html: keep-out zones not drawn (%s)", e)
    title = f"paintnet plan — {payload.get('name')}"
    arm = None
    if result.reach is not None and result.robot is not None:  # the cell check's arm
        from paintnet.robot.view import arm_block

        arm = arm_block(result.reach, result.robot, "plan")
    return build_view(
        layers, surface=result.surface, params=params, title=title, keep_out=ko, robot=arm
    )


def write_html(
    path: Path, result: Any, payload: dict[str, Any], mesh: Any, params: Any = None
) -> None:
    """``report.html``: figures table, the interactive view (:func:`plan_view`), strokes
    before/after, film maps (raster beside)."""
    import tempfile

    from paintnet.viz.film import FIGURE_FACES, render_film_png
    from paintnet.viz.png import DEFAULT_VIEWS, render_panels
    from paintnet.viz.view3d import view_fragment

    given = (payload.get("inputs") or {}).get("sketch")
    cols = [
        ("sketch (given program)" if given else "sketch (joined prediction)", "sketch"),
        ("plan", "final"),
        ("raster baseline", "raster"),
    ]
    cols = [(c, k) for c, k in cols if payload.get(k)]
    head = "".join(f"<th>{html.escape(c)}</th>" for c, _ in cols)
    body = "".join(
        f"<tr><td>{html.escape(label)}</td>"
        + "".join(f"<td>{_fmt(payload[k].get(key), spec)}</td>" for _, k in cols)
        + "</tr>"
        for label, key, spec in ROWS
    )
    images: list[tuple[str, str]] = []
    with tempfile.TemporaryDirectory() as tmp:
        t = Path(tmp)
        panels = []
        if result.sketch.num_strokes:
            panels.append(("sketch", result.sketch, None))
        panels.append(("plan (added passes included)", result.program, None))
        if result.baseline is not None and result.baseline.num_poses:
            panels.append(("raster baseline", result.baseline, None))
        render_panels(
            t / "strokes.png", panels, mesh.vertices, mesh.faces, DEFAULT_VIEWS[:2], dpi=60
        )
        images.append(("strokes: sketch, plan, raster baseline", _png_b64(t / "strokes.png")))
        s = result.surface
        for key, label in (("sketch", "sketch"), ("final", "plan"), ("raster", "raster baseline")):
            film = result.films.get(key)
            if film is None:
                continue
            f = t / f"film_{key}.png"
            title = f"film of the {label} (µm)"
            render_film_png(f, s.vertices, s.faces, film, title, max_faces=FIGURE_FACES)
            images.append((f"film thickness: {label}", _png_b64(f)))
    target = payload["params"]["target_film_um"]
    ko = payload.get("keep_out")
    ko_line = (
        f"<p>Keep-out zones: {ko['area_mm2']:.0f} mm², {ko['painted_area_percent']:.1f} % of it "
        f"gets some paint, {ko['above_target_percent']:.1f} % reaches the target, mean film "
        f"{ko['mean_film_um']:.2f} µm.</p>"
        if ko
        else ""
    )
    secs = ", ".join(f"{k} {v:.1f} s" for k, v in (payload["seconds"] or {}).items())
    secs_line = f"<p>Seconds per stage: {html.escape(secs)}.</p>" if secs else ""
    imgs = "".join(
        f"<figure><img src='data:image/png;base64,{b}' alt='{html.escape(c)}'>"
        f"<figcaption>{html.escape(c)}</figcaption></figure>"
        for c, b in images
    )
    counts = payload.get("counts") or {}
    style = _style_table(payload.get("style"))
    view = view_fragment(plan_view(result, payload, mesh, params))
    page = f"""<!doctype html><html><head><meta charset="utf-8">
<title>paintnet plan — {html.escape(str(payload.get("name")))}</title>
<style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto}}table{{border-collapse:collapse}}
td,th{{border:1px solid #ccc;padding:4px 8px;text-align:right}}td:first-child{{text-align:left}}
img{{max-width:100%}}</style></head><body data-status="loading">
<h1>paintnet plan — {html.escape(str(payload.get("name")))}</h1>
<p>Target film {target:g} µm. The plan keeps {counts.get("kept_from_sketch", 0)} strokes from the
sketch and adds {counts.get("added_passes", 0)} passes; every stroke has its own speed.
All films come from paintnet's open spray simulator; "paintable" is its notion of the surface a
gun can face at standoff.</p>
<div style="display:flex;gap:2em;align-items:flex-start">
<table><tr><th></th>{head}</tr>{body}</table>{style}</div>
{ko_line}{secs_line}
<h2>Interactive view</h2>
<p>The part coloured by film (µm; the target marked on the scale) and the strokes in execution
order: the time slider plays the gun along the plan and lays its film as it goes (the
simulator's deposits, frame by frame; the last frame is the plan's film). The sketch and the
raster baseline are layers with their own films.</p>
{view}
<h2>Pictures</h2>
{imgs}
<p>Replay: <code>paintnet simulate --mesh PART --trajectory trajectory.txt --timing-from plan.json
--target-film-um {target:g} --out SIM</code></p>
</body></html>
"""
    atomic_write_text(path, page)


def _speed_range(v: np.ndarray) -> dict[str, float]:
    """A stroke's speeds (its timing varies along it): slowest, mean over its poses, fastest."""
    return {
        "min_speed_mm_s": float(v.min()),
        "mean_speed_mm_s": float(v.mean()),
        "max_speed_mm_s": float(v.max()),
    }
