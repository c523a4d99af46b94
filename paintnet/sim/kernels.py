"""Numba kernel of the transfer formula over (gun position, vertex) candidate pairs.

The same arithmetic as :func:`paintnet.sim.deposition.transfer_rate_um_s`, fused into one pass
without temporaries (the numpy version spends most of its time allocating); the all-pairs numpy
reference in :mod:`paintnet.sim.naive` checks it in the tests.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from paintnet.sim.deposition import max_depth_mm
from paintnet.sim.params import SprayParams


@numba.njit(parallel=True, fastmath=False, cache=True)
def _rates(
    verts, normals, vi, ki, nozzles, dirs, h, R, depth, gaussian, beta, sigma, peak, two_sided
):
    n = len(vi)
    out = np.zeros(n)
    for m in numba.prange(n):
        v = vi[m]
        k = ki[m]
        vx = verts[v, 0] - nozzles[k, 0]
        vy = verts[v, 1] - nozzles[k, 1]
        vz = verts[v, 2] - nozzles[k, 2]
        axial = vx * dirs[k, 0] + vy * dirs[k, 1] + vz * dirs[k, 2]
        if axial <= 0.0 or axial > depth:
            continue
        dot_n = vx * normals[v, 0] + vy * normals[v, 1] + vz * normals[v, 2]
        if two_sided and dot_n > 0.0:
            dot_n = -dot_n
        if dot_n >= 0.0:  # back face (cos γ ≤ 0)
            continue
        d2 = vx * vx + vy * vy + vz * vz
        perp2 = d2 - axial * axial
        if perp2 < 0.0:
            perp2 = 0.0
        r = h * math.sqrt(perp2) / axial
        if r > R:
            continue
        if gaussian:
            f = peak * math.exp(-0.5 * (r / sigma) ** 2)
        else:
            base = 1.0 - (r / R) ** 2
            if base < 0.0:
                base = 0.0
            f = peak * base if beta == 2.0 else peak * base ** (beta - 1.0)
        dist = math.sqrt(d2)
        cos_b = axial / dist
        if cos_b > 1.0:
            cos_b = 1.0
        cos_g = -dot_n / dist
        out[m] = f * (h / dist) ** 2 * cos_g / cos_b**3
    return out


def pair_rates_um_s(
    vertices: np.ndarray,
    normals: np.ndarray,
    vi: np.ndarray,
    ki: np.ndarray,
    nozzles: np.ndarray,
    directions: np.ndarray,
    params: SprayParams,
) -> np.ndarray:
    """Film growth rate (µm/s, no occlusion) of vertex ``vi[m]`` under gun ``ki[m]``."""
    return _rates(
        vertices,
        normals,
        vi,
        ki,
        nozzles,
        directions,
        float(params.standoff_mm),
        float(params.footprint_radius_mm),
        float(max_depth_mm(params)),
        params.profile == "gaussian",
        float(params.beta),
        float(params.gaussian_sigma_mm),
        float(params.peak_rate_um_s),
        bool(params.two_sided),
    )
