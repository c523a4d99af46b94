"""The fast film simulator: cull, transfer, ray-cast, accumulate.

For every timed gun position (:mod:`paintnet.sim.path`) the candidate vertices are those in the
voxel-grid cells overlapping the smallest ball that holds the truncated spray cone
(:func:`paintnet.sim.deposition.cull_ball`); a numba kernel (:mod:`paintnet.sim.kernels`)
evaluates the transfer formula on them and keeps the pairs with paint. Each chunk of positions
goes to Embree in one batched occlusion call, and the film is accumulated with ``bincount``.
Because the ball provably holds every point that can receive paint, the result equals the
all-pairs computation (:mod:`paintnet.sim.naive`) up to float rounding.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from paintnet.sim.deposition import cull_ball, emitted_rate_um_mm2_s
from paintnet.sim.kernels import build_grid, painted_pairs
from paintnet.sim.params import SprayParams
from paintnet.sim.path import GunSamples
from paintnet.sim.surface import Surface

log = logging.getLogger(__name__)

POSITIONS_PER_CHUNK = 512
"""Gun positions per kernel + Embree batch (bounds memory to ~50 bytes × painted pairs)."""


@dataclass(frozen=True)
class Film:
    """A simulated film: µm per evaluation vertex, plus the paint the gun emitted (µm·mm²)."""

    thickness_um: np.ndarray
    emitted_um_mm2: float


def deposits(
    surface: Surface, samples: GunSamples, params: SprayParams
) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The film each gun position lays on each vertex: ``(position, vertex, µm)`` arrays per
    batch of positions (indices into ``samples`` and the surface; pairs with paint only, occluded
    pairs carry 0). :func:`simulate_film` sums them per vertex; the reports' film playback
    (:mod:`paintnet.viz.view3d`) per stretch of the program."""
    if len(samples) == 0 or params.peak_rate_um_s == 0:
        return
    c, radius = cull_ball(params)
    nozzles = samples.nozzles(params.standoff_mm)
    directions = np.ascontiguousarray(samples.directions)
    centres = nozzles + c * directions
    grid = build_grid(surface.vertices, surface.normals, 0.5 * radius)
    shift = surface.occluder.origin
    for lo in range(0, len(samples), POSITIONS_PER_CHUNK):
        sl = slice(lo, lo + POSITIONS_PER_CHUNK)
        pairs = painted_pairs(
            grid, nozzles[sl], directions[sl], centres[sl],
            radius, params, shift,
        )  # fmt: skip
        rate = pairs.rate_um_s
        if params.occlusion and len(rate):
            blocked = surface.occluder.blocked_shifted(
                pairs.ray_origin, pairs.ray_direction, pairs.ray_length
            )
            rate[blocked] = 0.0
        yield pairs.position + lo, pairs.vertex, rate * samples.dt_s[sl][pairs.position]


def simulate_film(surface: Surface, samples: GunSamples, params: SprayParams) -> Film:
    """Film on ``surface`` from timed gun positions (see the module docstring)."""
    nv = surface.num_vertices
    film = np.zeros(nv)
    emitted = float(samples.dt_s.sum()) * emitted_rate_um_mm2_s(params)
    for _, vertex, um in deposits(surface, samples, params):
        film += np.bincount(vertex, weights=um, minlength=nv)
    return Film(film, emitted)
