"""In-memory entry points of the simulator (re-exported by :mod:`paintnet.sim`)."""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from paintnet.program import Program, Timing
from paintnet.sim.coverage import film_metrics, paint_coverage
from paintnet.sim.film import Film, simulate_film
from paintnet.sim.paintable import paintable_mask, paintable_metrics
from paintnet.sim.params import SprayParams
from paintnet.sim.path import GunSamples, gun_samples
from paintnet.sim.surface import Surface, prepare_surface

log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Films on one part's evaluation surface and the metrics derived from them.

    ``film_um`` / ``reference_film_um`` are per evaluation vertex; :meth:`film_at_mesh_vertices`
    gives the film at the part's own vertices in file order (the first
    ``surface.num_original`` entries, or their cells' on a clustered surface).
    """

    surface: Surface
    params: SprayParams
    film_um: np.ndarray
    metrics: dict[str, Any]
    reference_film_um: np.ndarray | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def film_at_mesh_vertices(self) -> np.ndarray:
        return self.surface.at_mesh_vertices(self.film_um)


def _surface(mesh: Any, params: SprayParams) -> Surface:
    if isinstance(mesh, Surface):
        if mesh.max_edge_mm != params.max_edge_mm:
            log.debug("reusing a surface built with max_edge_mm=%s", mesh.max_edge_mm)
        return mesh
    return prepare_surface(mesh, params)


def _timing_metrics(
    program: Program, timing: Timing | None, params: SprayParams, spray_time_s: float
) -> dict[str, Any]:
    """The timing a film was simulated with: rule, its value, and the cycle time (spray time
    as integrated, single-pose dwells included, plus the air moves between strokes)."""
    t = timing or Timing.constant_speed(params.gun_speed_mm_s)
    air = t.air_time_s(program, params.standoff_mm)
    return {**t.describe(), "air_speed_mm_s": t.air_speed_mm_s, "cycle_time_s": spray_time_s + air}


def _film_report(
    program: Program,
    timing: Timing | None,
    samples: GunSamples,
    film: Film,
    surface: Surface,
    paintable: np.ndarray,
    params: SprayParams,
) -> dict[str, Any]:
    """Film, time and paintable-area metrics of one simulated program (the program's and the
    reference's are the same keys)."""
    thickness, areas, target = film.thickness_um, surface.vertex_areas, params.target_film_um
    metrics: dict[str, Any] = film_metrics(thickness, areas, film.emitted_um_mm2, target)
    metrics["gun_positions"] = len(samples)
    metrics["spray_time_s"] = float(samples.dt_s.sum())
    metrics.update(_timing_metrics(program, timing, params, metrics["spray_time_s"]))
    metrics.update(paintable_metrics(thickness, areas, paintable, target))
    return metrics


def simulate_thickness(
    mesh: Any, program: Program, params: SprayParams | None = None, timing: Timing | None = None
) -> np.ndarray:
    """Film in µm per evaluation vertex (``mesh``: trimesh, ``(V, F)`` arrays or a Surface).

    Build the Surface once with :func:`prepare_surface` to simulate many programs on one part.
    ``timing`` None: constant speed at ``params.gun_speed_mm_s``.
    """
    params = params or SprayParams()
    surface = _surface(mesh, params)
    return simulate_film(surface, gun_samples(program, params, timing), params).thickness_um


def simulate_part(
    mesh: Any,
    program: Program,
    reference_program: Program | None = None,
    params: SprayParams | None = None,
    timing: Timing | None = None,
    reference_timing: Timing | None = None,
) -> SimulationResult:
    """Simulate a program (and optionally the reference/expert program) and score it.

    ``timing`` / ``reference_timing`` None: constant speed at ``params.gun_speed_mm_s``.
    """
    params = params or SprayParams()
    t0 = time.perf_counter()
    surface = _surface(mesh, params)
    t1 = time.perf_counter()
    samples = gun_samples(program, params, timing)
    film = simulate_film(surface, samples, params)
    paintable = paintable_mask(surface, params.standoff_mm)
    metrics = _film_report(program, timing, samples, film, surface, paintable, params)
    ref_film = None
    if reference_program is not None:
        ref_samples = gun_samples(reference_program, params, reference_timing)
        # e.g. scoring the expert against itself
        same = reference_program is program and reference_timing == timing
        ref = film if same else simulate_film(surface, ref_samples, params)
        ref_film = ref.thickness_um
        metrics.update(
            paint_coverage(
                film.thickness_um,
                ref_film,
                surface.vertex_areas,
                params.pc_percentile,
                surface.faces,
            )  # fmt: skip
        )
        metrics["reference"] = _film_report(
            reference_program, reference_timing, ref_samples, ref, surface, paintable, params
        )
    else:
        metrics["pc_percent"] = None
        metrics["pc_area_percent"] = None
    t2 = time.perf_counter()
    extra = {"surface_s": t1 - t0, "simulate_s": t2 - t1}
    return SimulationResult(surface, params, film.thickness_um, metrics, ref_film, extra)


def evaluate_coverage(
    mesh: Any,
    program: Program,
    reference_program: Program | None = None,
    params: SprayParams | None = None,
    timing: Timing | None = None,
    reference_timing: Timing | None = None,
) -> dict[str, Any]:
    """Metrics only (see :mod:`paintnet.sim.coverage`); PC keys need a reference program."""
    return simulate_part(mesh, program, reference_program, params, timing, reference_timing).metrics


def simulate_many(
    items: Sequence[tuple[Any, Program] | tuple[Any, Program, Program | None]],
    params: SprayParams | None = None,
) -> list[dict[str, Any]]:
    """:func:`evaluate_coverage` over many parts: items are ``(mesh, program[, reference])``.

    A plain loop in this process: each part already uses every core in its ball queries, and
    Embree scenes do not pickle, so a process pool would mostly add copying.
    """
    out = []
    for item in items:
        mesh, program = item[0], item[1]
        ref = item[2] if len(item) > 2 else None
        out.append(evaluate_coverage(mesh, program, ref, params))
    return out
