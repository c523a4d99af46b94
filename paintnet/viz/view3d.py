"""The interactive 3-D view of every report (``paintnet plan``, ``paintnet demo``, ``paintnet view``).

One builder (:func:`build_view`) makes the page data; :func:`view_fragment` (a block inside a
report page) and :func:`view_page` (a whole page) inline it with three.js (vendored under
``assets/three/``, MIT, see its README) and the viewer (``assets/viewer3d.js``), so the file opens
offline from disk: no network, no other file.

What the page shows: the part shaded and coloured by a film map (grey unpainted, green → yellow
up to the colour-scale top, the target film marked on the µm scale), each :class:`Layer`'s
strokes (a program: plan, sketch, raster, expert, ...; switched on and off), the air moves
between strokes, keep-out zones (boxes and faces) and a time slider that plays the gun along the
chosen layer in execution order. A layer with ``play`` set lays its film as the gun goes: the
film after each *frame* (a stroke, a part of a long stroke, or a group of strokes when there
are many) is the simulator's own deposit (:func:`paintnet.sim.film.deposits`, which
:func:`~paintnet.sim.film.simulate_film` sums) of the gun positions up to there (:func:`paintnet.sim.gun_samples` of each stroke with its share of the
layer's timing), so the last frame is the simulator's film of the whole program (film is linear
in the gun positions' dwell times; float rounding aside). Frames are stored cumulative, per
display vertex, as ``uint16`` of µm / ``scale_um`` (base64), so the final frame is within
``scale_um / 2`` of the simulator's film by construction; the frame count is capped so the page
stays small (:data:`FRAME_BYTES`: under 7 MB of base64 frames, e.g. 120 frames of a
20 000-vertex part).

Display vertices. The film lives on the simulator's evaluation surface (a :class:`Surface`); a
big surface is reduced for display by vertex clustering
(:func:`paintnet.viz.html.display_clusters`) and each display vertex shows the area-weighted
mean of its evaluation vertices' film, so the page's area-weighted mean film (``weights``: the
clusters' areas) equals the simulator's ``mean_film_all_um``.

Status (read by the headless-browser tests, as the old canvas viewer did). After the first
render the page sets ``document.title`` and ``body[data-status]`` to ``ok`` (``error:<message>``
on failure; ``playing`` while ``#play=all`` runs) and ``body`` ``data-frame``, ``data-frames``,
``data-time``, ``data-film-mean`` (area-weighted mean of the film shown, µm) and
``data-faces``; ``window.paintnetStatus`` holds the same. The location hash drives it:
``#play=end`` jumps to the end, ``#play=all`` plays every frame and then reports ``ok``,
``layer=NAME`` picks the layer, ``dump=film`` writes the displayed film into
the hidden ``pre#paintnet-film`` (JSON).

Page data (``<script type="application/json" id="paintnet-view-data">``)::

    {"version": 1, "title", "units": "mm",
     "mesh": {"vertices": f32 (V, 3), "faces": u32 (F, 3), "weights": f32 (V,) mm²,
              "source": "evaluation surface" | "part", "source_vertices", "reduced"},
     "film_scale": {"unit": "µm", "max_um", "target_um"},
     "layers": [{"name", "visible", "strokes": [{"id", "poses": f32 (n, 6)}],
                 "times": f32 (N,) s at each pose, "cycle_s",
                 "film": null | {"frames": F, "scale_um", "data": u16 (F, V) cumulative,
                                 "time_s": [F], "stroke": [F], "gun": f32 (F, 6),
                                 "mean_um", "max_um", "played": bool}}],
     "keep_out": null | {"boxes": [[[x, y, z], [x, y, z]], ...], "triangles": f32 (T, 3, 3)},
     "camera": {"elev_deg", "azim_deg"},
     "robot": null | {"name", "layer", "num_poses", "samples": S, "points": J,
               "pose": u32 (S,) pose index in the layer, "piece": u32 (S,), "station": u16 (S,),
               "status": u8 (S,) index into "statuses", "drawn": u8 (S,),
               "chain": f32 (S, J, 3) mm, "statuses", "failed", "warned", "radii_mm": [J - 1],
               "stations": [{"base": [x, y, z, yaw_deg], "positioner_deg", "lift_mm"}],
               "positioner": null | {"kind": "hanger", "axis_mm": [x, y]}, "note",
               "summary": {...}}}

(f32 / u8 / u16 / u32: little-endian base64.) ``robot``: the cell check's arm
(:func:`paintnet.robot.view.arm_block`): the link chain (joint origins, flange, nozzle) in the
part frame at sampled poses of the layer ``layer``, drawn as the gun plays along that layer;
``stations`` the robot bases in the part frame (with the hanger the part turns, so in the
part's frame the robot moves around it). The page status then carries ``robot-samples``,
``robot-sample`` (the sample drawn, -1: none), ``robot-status`` and ``robot-station``;
``dump=robot`` writes the drawn chain into the hidden ``pre#paintnet-robot`` (JSON).
"""

from __future__ import annotations

import base64
import html
import json
import logging
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from paintnet.io.atomic import atomic_write_text
from paintnet.program import Program, Timing
from paintnet.viz.html import DEFAULT_MAX_FACES, Clusters, display_clusters

log = logging.getLogger(__name__)

MAX_FRAMES = 120
"""Film frames of a played layer at most."""
FRAME_BYTES = 5_000_000
"""Raw bytes of ``uint16`` film frames per played layer at most (base64 adds a third)."""
CAMERA = (30.0, -60.0)
"""Initial camera (elevation°, azimuth°), the PNG pictures' iso view."""


@dataclass(frozen=True)
class Layer:
    """One program drawn in the view.

    ``film_um``: its film per source vertex (the evaluation surface's, or the mesh's without a
    surface), drawn as the final frame. ``play``: lay the film along the program frame by frame
    (needs the :class:`~paintnet.sim.Surface`); ``film_um`` is then only checked against it.
    ``timing`` None: constant speed at the spray parameters' gun speed.
    """

    name: str
    program: Program
    timing: Timing | None = None
    film_um: np.ndarray | None = None
    play: bool = False
    visible: bool = True


@dataclass(frozen=True)
class KeepOutView:
    """Keep-out zones to draw: boxes ``(B, 2, 3)`` (min, max) and triangles ``(T, 3, 3)`` mm."""

    boxes: np.ndarray
    triangles: np.ndarray


def keep_out_view(keepout: Any, mesh: Any) -> KeepOutView:
    """A :class:`~paintnet.plan.keepout.KeepOut`'s boxes and faces (of ``mesh``) to draw."""
    v, f = np.asarray(mesh.vertices, np.float64), np.asarray(mesh.faces, np.int64)
    tris = v[f[np.asarray(keepout.faces, np.int64)]] if len(keepout.faces) else np.zeros((0, 3, 3))
    return KeepOutView(np.asarray(keepout.boxes, np.float64).reshape(-1, 2, 3), tris)


def _b64(a: np.ndarray, dtype: str) -> str:
    return base64.b64encode(np.ascontiguousarray(a, dtype=dtype).tobytes()).decode("ascii")


def stroke_timing(timing: Timing, program: Program, k: int) -> Timing:
    """The timing of stroke ``k`` alone (as a one-stroke program)."""
    if timing.rule == "per-stroke-speed":
        speeds = timing.stroke_speeds_mm_s or ()
        return Timing.per_stroke_speed([speeds[k]], timing.air_speed_mm_s)
    if timing.rule == "per-pose-speed":
        lo = int(program.stroke_starts[k])
        hi = lo + int(program.stroke_lengths[k])
        speeds = (timing.pose_speeds_mm_s or ())[lo:hi]
        return Timing.per_pose_speed(speeds, timing.air_speed_mm_s)
    return timing


@dataclass(frozen=True)
class Frames:
    """A played layer's film: cumulative per display vertex after each frame, and when."""

    films: np.ndarray
    """``(F, V')`` µm, cumulative (the last row is the whole program's film)."""
    time_s: np.ndarray
    stroke: np.ndarray
    gun: np.ndarray
    """``(F, 6)`` the gun's last deposit point and spray direction in each frame."""


def film_frames(
    surface: Any,
    program: Program,
    timing: Timing | None,
    params: Any,
    max_frames: int = MAX_FRAMES,
    clusters: Clusters | None = None,
) -> Frames:
    """The film after each frame of ``program`` (module docstring), from the simulator's
    deposits (:func:`paintnet.sim.film.deposits`) of the gun positions of each stroke.

    ``clusters``: the display reduction (each display vertex the area-weighted mean of its
    evaluation vertices); None: per evaluation vertex. Strokes get frames in proportion to
    their gun positions, at least one each; with more strokes than ``max_frames``,
    consecutive strokes share a frame.
    """
    from paintnet.sim.film import deposits
    from paintnet.sim.path import GunSamples, gun_samples

    timing = timing or Timing.constant_speed(params.gun_speed_mm_s)
    times = timing.pose_times_s(program, params.standoff_mm)
    starts = program.stroke_starts
    ends = starts + program.stroke_lengths - 1
    per_stroke = [
        gun_samples(Program.from_strokes([stroke]), params, stroke_timing(timing, program, k))
        for k, stroke in enumerate(program.strokes())
    ]
    n = np.array([len(g) for g in per_stroke], dtype=np.int64)
    ns = len(per_stroke)
    max_frames = max(1, int(max_frames))
    # each frame ends after sample ``cut[f]`` of stroke ``last[f]`` (samples in stroke order)
    last: list[int] = []
    cut: list[int] = []
    if ns > max_frames:
        for b in np.unique(np.round(np.linspace(0, ns, max_frames + 1)).astype(int))[1:]:
            last.append(int(b) - 1)
            cut.append(int(n[b - 1]))
    else:
        extra = np.floor((max_frames - ns) * n / max(int(n.sum()), 1)).astype(int)
        for k in range(ns):
            pieces = int(min(max(int(n[k]), 1), 1 + extra[k]))
            for e in np.round(np.linspace(0, n[k], pieces + 1)).astype(int)[1:]:
                last.append(k)
                cut.append(int(e))
    offset = np.concatenate([[0], np.cumsum(n)])
    frame_end = offset[np.array(last)] + np.array(cut)  # global sample index after each frame
    nf = len(last)
    samples = GunSamples(
        np.concatenate([g.points for g in per_stroke]),
        np.concatenate([g.directions for g in per_stroke]),
        np.concatenate([g.dt_s for g in per_stroke]),
    )
    frame_of = np.searchsorted(frame_end, np.arange(len(samples)), side="right")
    if clusters is None:
        nv, where = surface.num_vertices, np.arange(surface.num_vertices)
        share = np.ones(surface.num_vertices)
    else:
        areas = np.asarray(surface.vertex_areas, dtype=np.float64)
        nv, where = clusters.num_vertices, clusters.cluster
        total = clusters.total(areas)
        share = areas / np.where(total > 0, total, 1.0)[where]
    films = np.zeros(nf * nv)
    for pos, vertex, um in deposits(surface, samples, params):
        key = frame_of[pos] * nv + where[vertex]
        films += np.bincount(key, weights=um * share[vertex], minlength=nf * nv)
    films = np.cumsum(films.reshape(nf, nv), axis=0)
    t_s, gun = [], []
    for k, e in zip(last, cut):
        spray = float(times[ends[k]] - times[starts[k]])
        t_s.append(float(times[starts[k]]) + min(float(per_stroke[k].dt_s[:e].sum()), spray))
        i = max(e - 1, 0)
        gun.append(np.concatenate([per_stroke[k].points[i], per_stroke[k].directions[i]]))
    return Frames(films, np.array(t_s), np.array(last), np.array(gun).reshape(-1, 6))


def _quantised(films: np.ndarray) -> tuple[str, float]:
    """``(F, V)`` cumulative films as base64 ``uint16`` and the µm per unit."""
    top = float(films.max()) if films.size else 0.0
    scale = top / 65535.0 if top > 0 else 1.0
    q = np.clip(np.round(films / scale), 0, 65535).astype("<u2")
    return base64.b64encode(q.tobytes()).decode("ascii"), scale


def _film_block(frames: Frames, weights: np.ndarray, played: bool) -> dict[str, Any]:
    data, scale = _quantised(frames.films)
    final = frames.films[-1]
    w = float(weights.sum())
    return {
        "frames": len(frames.films),
        "scale_um": scale,
        "data": data,
        "time_s": [float(t) for t in frames.time_s],
        "stroke": [int(s) for s in frames.stroke],
        "gun": _b64(frames.gun, "<f4"),
        "mean_um": float((final * weights).sum() / w) if w > 0 else 0.0,
        "max_um": float(final.max()) if final.size else 0.0,
        "played": played,
    }


def build_view(
    layers: list[Layer],
    *,
    surface: Any = None,
    vertices: np.ndarray | None = None,
    faces: np.ndarray | None = None,
    params: Any = None,
    title: str = "paintnet",
    keep_out: KeepOutView | None = None,
    max_faces: int = DEFAULT_MAX_FACES,
    max_frames: int = MAX_FRAMES,
    frame_bytes: int = FRAME_BYTES,
    robot: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The page data (module docstring) of ``layers`` on a part.

    The part is ``surface`` (the simulator's evaluation surface: films per its vertices, and
    the one a played layer is simulated on) or ``vertices`` / ``faces`` (films per mesh vertex;
    no playback of the film). Without either, only the strokes are drawn. ``robot``: the arm
    block (:func:`paintnet.robot.view.arm_block`), for the layer it names (same poses).
    """
    from paintnet.sim import SprayParams
    from paintnet.sim.surface import vertex_areas_mm2
    from paintnet.viz.film import film_scale_um

    params = params or SprayParams()
    mesh = None
    clusters: Clusters | None = None
    weights: np.ndarray | None = None
    src_v: np.ndarray | None = None
    src_f: np.ndarray | None = None
    src_w: np.ndarray | None = None
    source = None
    if surface is not None:
        src_v, src_f = np.asarray(surface.vertices), np.asarray(surface.faces)
        src_w = np.asarray(surface.vertex_areas, dtype=np.float64)
        source = "evaluation surface"
    elif vertices is not None and faces is not None and len(faces):
        src_v, src_f = np.asarray(vertices, np.float64), np.asarray(faces, np.int64)
        src_w = vertex_areas_mm2(src_v, src_f)
        source = "part"
    if src_v is not None and src_f is not None and src_w is not None:
        clusters = display_clusters(src_v, src_f, max_faces)
        weights = clusters.total(src_w)
        mesh = {
            "vertices": _b64(clusters.vertices, "<f4"),
            "faces": _b64(clusters.faces, "<u4"),
            "weights": _b64(weights, "<f4"),
            "source": source,
            "source_vertices": len(src_v),
            "reduced": clusters.num_vertices < len(src_v),
        }

    def reduce(x: np.ndarray) -> np.ndarray:
        assert clusters is not None
        return clusters.mean(x, src_w)

    scale_top = None
    out_layers = []
    for layer in layers:
        prog = layer.program
        timing = layer.timing or Timing.constant_speed(params.gun_speed_mm_s)
        times = timing.pose_times_s(prog, params.standoff_mm)
        given = layer.film_um
        if given is not None:
            given = np.asarray(given, dtype=np.float64).reshape(-1)
            if src_v is None or len(given) != len(src_v):
                n = 0 if src_v is None else len(src_v)
                raise ValueError(
                    f"layer {layer.name!r}: film has {len(given)} values, the part {n} vertices"
                )
        film = None
        if layer.play and surface is not None and weights is not None and prog.num_poses:
            nv = clusters.num_vertices if clusters is not None else 1
            cap = min(max_frames, max(1, frame_bytes // (2 * nv)))
            frames = film_frames(surface, prog, layer.timing, params, cap, clusters)
            if given is not None:
                expect = reduce(given)
                err = float(np.abs(frames.films[-1] - expect).max())
                if err > 1e-6 * max(float(expect.max()), 1e-9):
                    log.warning(
                        "layer %r: the frames' film differs from the given one by %.3g µm",
                        layer.name,
                        err,
                    )
            film = _film_block(frames, weights, True)
            final = frames.films[-1]
        elif given is not None and weights is not None:
            end = float(times[-1]) if len(times) else 0.0
            last = np.array([max(prog.num_strokes - 1, 0)])
            frames = Frames(reduce(given)[None], np.array([end]), last, np.zeros((1, 6)))
            film = _film_block(frames, weights, False)
            final = frames.films[-1]
        if film is not None and scale_top is None:
            scale_top = film_scale_um(final)
        out_layers.append(
            {
                "name": layer.name,
                "visible": bool(layer.visible),
                "strokes": [
                    {"id": int(i), "poses": _b64(st, "<f4")}
                    for i, st in zip(prog.stroke_ids, prog.strokes())
                ],
                "times": _b64(times, "<f4"),
                "cycle_s": float(times[-1]) if len(times) else 0.0,
                "film": film,
            }
        )
    target = float(params.target_film_um)
    top = max(scale_top or 0.0, 1.25 * target)
    ko = None
    if keep_out is not None and (len(keep_out.boxes) or len(keep_out.triangles)):
        ko = {
            "boxes": np.asarray(keep_out.boxes, np.float64).reshape(-1, 2, 3).tolist(),
            "triangles": _b64(np.asarray(keep_out.triangles).reshape(-1, 9), "<f4"),
        }
    return {
        "version": 1,
        "title": title,
        "units": "mm",
        "mesh": mesh,
        "film_scale": {"unit": "µm", "max_um": top, "target_um": target},
        "layers": out_layers,
        "keep_out": ko,
        "camera": {"elev_deg": CAMERA[0], "azim_deg": CAMERA[1]},
        "standoff_mm": float(params.standoff_mm),
        "robot": _robot_block(robot, layers),
    }


def _robot_block(robot: dict[str, Any] | None, layers: list[Layer]) -> dict[str, Any] | None:
    """``robot`` if it fits the layer it names (its pose count), else None with a warning."""
    if robot is None:
        return None
    named = [layer for layer in layers if layer.name == robot.get("layer")]
    if not named or named[0].program.num_poses != robot.get("num_poses"):
        log.warning(
            "robot arm not drawn: its %s poses do not match a layer %r",
            robot.get("num_poses"),
            robot.get("layer"),
        )
        return None
    return robot


def _asset(name: str) -> str:
    return resources.files("paintnet.viz").joinpath(f"assets/{name}").read_text(encoding="utf-8")


def _scripts(data: dict[str, Any]) -> str:
    """The data block, three.js and the viewer, inline."""
    text = json.dumps(data, allow_nan=False).replace("</", "<\\/")
    # The library's only URL-like strings (the XHTML namespace, a loader's URL test): written
    # with a \u escape (the same string to JS) so the page carries no address at all.
    lib = _asset("three/three.min.js").replace("http", "\\u0068ttp")
    js = _asset("viewer3d.js")
    for s in (lib, js):
        if "</script" in s.lower() or "<!--" in s:
            raise RuntimeError("an inlined script must not contain '</script' or '<!--'")
    return (
        f'<script type="application/json" id="paintnet-view-data">{text}</script>\n'
        f"<script>\n{lib}\n</script>\n<script>\n{js}\n</script>\n"
    )


_CONTROLS = """<div class="pn-bar">
<span class="pn-group" id="pn-layers"></span>
<label>film <select id="pn-film"></select></label>
<label><input type="checkbox" id="pn-part" checked> part</label>
<label><input type="checkbox" id="pn-air"> air moves</label>
<label><input type="checkbox" id="pn-arrows"> spray arrows</label>
<label><input type="checkbox" id="pn-below"> mark below target</label>
</div>
<div class="pn-bar"><button type="button" id="pn-play">play</button>
<input type="range" id="pn-time" min="0" max="1000" value="1000" style="flex:1">
<span id="pn-clock"></span></div>
<div id="pn-canvas" style="position:relative;flex:1;min-height:200px">
<canvas id="pn-legend" width="300" height="48"
 style="position:absolute;right:8px;bottom:8px;background:rgba(255,255,255,.85)"></canvas>
<div id="pn-info" style="position:absolute;left:8px;top:6px;color:#444"></div></div>
"""

_STYLE = """<style>
#pn-view { display: flex; flex-direction: column; border: 1px solid #ddd; background: #fff;
  font: 13px system-ui, sans-serif; color: #222; }
#pn-view .pn-bar { display: flex; flex-wrap: wrap; gap: 10px; align-items: center;
  padding: 4px 8px; border-bottom: 1px solid #eee; }
#pn-view canvas { display: block; }
#pn-view .pn-group > * { margin-right: 10px; }
</style>"""


def view_fragment(data: dict[str, Any], height: str = "620px") -> str:
    """The view as a block inside a report page (one per page)."""
    return (
        f'{_STYLE}\n<div id="pn-view" style="height:{html.escape(height)}">\n{_CONTROLS}</div>\n'
        + _scripts(data)
    )


def view_page(data: dict[str, Any]) -> str:
    """The view as a whole page (``paintnet view``)."""
    title = html.escape(str(data.get("title") or "paintnet"))
    return (
        '<!doctype html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{title}</title>\n<style>html, body {{ margin: 0; height: 100%; }}</style>\n"
        '</head>\n<body data-status="loading">\n'
        + view_fragment(data, height="100vh")
        + "</body>\n</html>\n"
    )


def write_view(
    path: str | Path,
    layers: list[Layer],
    **kwargs: Any,
) -> Path:
    """:func:`build_view` as a whole page written to ``path`` (atomically)."""
    atomic_write_text(path, view_page(build_view(layers, **kwargs)))
    return Path(path)
