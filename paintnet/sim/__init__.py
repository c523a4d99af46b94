"""An open spray-painting simulator and the paint coverage (PC) metric.

The paper's coverage numbers come from a proprietary simulator; this one is open, physically
grounded ([Balkan-Arikan], [Conner] in docs/REFERENCES.md) and fast, so any program — learned,
expert or from a raster planner — can be scored on any part. It is an approximation: its numbers are
not the paper's.

Model. A conic gun with its nozzle ``standoff_mm`` behind each deposit point sprays a radial
flux footprint (beta by default, Gaussian optional) that is transferred to each surface point by
``f_s = f_p · (h/d)² · cos γ / cos³ β``; back faces and points hidden from the nozzle (Embree
ray casting) get nothing. Strokes are travelled as the program's
:class:`~paintnet.program.Timing` says (``timing=``; default: constant ``gun_speed_mm_s``;
per-pose timing gives every pose interval the same time, so pose spacing carries the speed) and
integrated at a fixed arc-length step; single-pose strokes are held for ``dwell_s``. The film is evaluated on the part
subdivided to ``max_edge_mm``; the part's own vertices keep their indices (first
``num_original`` evaluation vertices). Units: mm, s, film in µm. Parameters:
:class:`SprayParams`.

Public API::

    params = SprayParams()                                   # defaults from paintnet.conventions
    surface = prepare_surface(mesh, params)                  # trimesh or (V, F); reuse per part
    film = simulate_thickness(surface, program, params)      # (V_eval,) µm
    pc = paint_coverage(pred_film, ref_film, surface.vertex_areas)   # {"pc_percent", ...}
    m = evaluate_coverage(mesh, program, reference_program, params)  # all metrics, one dict
    res = simulate_part(mesh, program, reference_program, params)    # films + metrics
    ms = simulate_many([(mesh, program, reference), ...], params)    # list of metric dicts
    ok = paintable_mask(surface, params.standoff_mm)         # (V_eval,) gun fits along the normal
    prog = segments_program(segments)                        # (S, L, 6) -> one stroke each

Programs must be in millimetres in the part's frame: convert model-space predictions back with
``Normalization.poses_from_model`` first. Predicted segments (unordered) are run as one stroke
each via :func:`segments_program`. Preparing the surface (subdivision, normals, Embree scene)
costs more than one program on small parts, so build it once per part and pass the
:class:`Surface` wherever a mesh is accepted. :func:`simulate_many` is a plain loop (each part
already uses every core in the numba kernel; Embree scenes do not pickle).

Outputs per vertex refer to the evaluation surface; the part's own vertices, in file order, are
the first ``surface.num_original`` entries. The absolute metrics and the PC definition are in
:mod:`paintnet.sim.coverage`; the flux scale (≈ 20 µm peak for one pass at 400 mm/s) in
:mod:`paintnet.sim.params`.

``paintnet simulate`` wraps :func:`simulate_part` and
:func:`paintnet.viz.sim_report.write_report` (report.json, thickness.npy, PLY, PNG: it draws,
so it lives in the pictures' layer above the simulator).
"""

from paintnet.sim.api import (
    SimulationResult,
    evaluate_coverage,
    simulate_many,
    simulate_part,
    simulate_thickness,
)
from paintnet.sim.coverage import film_metrics, paint_coverage
from paintnet.sim.paintable import paintable_mask, paintable_metrics
from paintnet.sim.params import SprayParams
from paintnet.sim.path import GunSamples, gun_samples, segments_program
from paintnet.sim.surface import Surface, prepare_surface
from paintnet.sim.visibility import EmbreeMissingError

__all__ = [
    "EmbreeMissingError",
    "GunSamples",
    "SimulationResult",
    "SprayParams",
    "Surface",
    "evaluate_coverage",
    "film_metrics",
    "gun_samples",
    "paint_coverage",
    "paintable_mask",
    "paintable_metrics",
    "prepare_surface",
    "segments_program",
    "simulate_many",
    "simulate_part",
    "simulate_thickness",
]
