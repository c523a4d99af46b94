"""The fast film simulator: cull, transfer, ray-cast, accumulate.

For every timed gun position (:mod:`paintnet.sim.path`) the candidate vertices are those in the
smallest ball holding the truncated spray cone (:func:`paintnet.sim.deposition.cull_ball`),
found with a cKDTree for a chunk of positions at once. The transfer formula (a numba kernel, :mod:`paintnet.sim.kernels`) rejects
points outside the cone, too deep or back-facing; the survivors of a chunk go to Embree in one batched
occlusion call, and the film is accumulated with ``bincount``. Because the ball provably holds
every point that can receive paint, the result equals the all-pairs computation
(:mod:`paintnet.sim.naive`) exactly up to float rounding.
"""

from __future__ import annotations

import itertools
import logging
from dataclasses import dataclass

import numpy as np

from paintnet.sim.deposition import cull_ball, emitted_rate_um_mm2_s
from paintnet.sim.kernels import pair_rates_um_s
from paintnet.sim.params import SprayParams
from paintnet.sim.path import GunSamples
from paintnet.sim.surface import Surface

log = logging.getLogger(__name__)

PAIRS_PER_CHUNK = 1_500_000
"""Rough bound on candidate pairs processed at once (memory ≈ 200 bytes per pair)."""


@dataclass(frozen=True)
class Film:
    """A simulated film: µm per evaluation vertex, plus the paint the gun emitted (µm·mm²)."""

    thickness_um: np.ndarray
    emitted_um_mm2: float


def simulate_film(
    surface: Surface, samples: GunSamples, params: SprayParams, workers: int = -1
) -> Film:
    """Film on ``surface`` from timed gun positions (see the module docstring).

    ``workers`` is passed to the cKDTree ball queries (-1: all cores).
    """
    nv = surface.num_vertices
    film = np.zeros(nv)
    emitted = float(samples.dt_s.sum()) * emitted_rate_um_mm2_s(params)
    if len(samples) == 0 or params.peak_rate_um_s == 0:
        return Film(film, emitted)
    h = params.standoff_mm
    c, radius = cull_ball(params)
    nozzles = samples.nozzles(h)
    centres = nozzles + c * samples.directions
    # size chunks from the candidate count of a few probe positions
    probe = surface.tree.query_ball_point(
        centres[:: max(1, len(samples) // 32)], radius, return_length=True
    )
    per_pos = max(1.0, float(np.max(probe)))
    chunk = int(np.clip(PAIRS_PER_CHUNK / per_pos, 1, 4096))
    for lo in range(0, len(samples), chunk):
        sl = slice(lo, lo + chunk)
        lists = surface.tree.query_ball_point(
            centres[sl], radius, workers=workers, return_sorted=False
        )
        counts = np.fromiter(map(len, lists), dtype=np.int64, count=len(lists))
        total = int(counts.sum())
        if total == 0:
            continue
        vi = np.fromiter(itertools.chain.from_iterable(lists), dtype=np.int64, count=total)
        ki = np.repeat(np.arange(lo, lo + len(lists)), counts)
        film += _accumulate(surface, samples, nozzles, ki, vi, params, nv)
    return Film(film, emitted)


def _accumulate(
    surface: Surface,
    samples: GunSamples,
    nozzles: np.ndarray,
    ki: np.ndarray,
    vi: np.ndarray,
    params: SprayParams,
    nv: int,
) -> np.ndarray:
    rate = pair_rates_um_s(
        surface.vertices, surface.normals, vi, ki, nozzles, samples.directions, params
    )
    hit = np.flatnonzero(rate > 0)
    ki, vi, rate = ki[hit], vi[hit], rate[hit]
    if params.occlusion and len(ki):
        v = surface.vertices[vi] - nozzles[ki]
        dist = np.sqrt(np.einsum("ij,ij->i", v, v))
        blocked = surface.occluder.blocked(nozzles[ki], v / dist[:, None], dist - params.ray_eps_mm)
        rate[blocked] = 0.0
    return np.bincount(vi, weights=rate * samples.dt_s[ki], minlength=nv)
