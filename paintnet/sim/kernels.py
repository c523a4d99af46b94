"""Numba kernels: voxel-grid culling fused with the transfer formula.

Vertices are bucketed in a uniform grid (cells of half the cull-ball radius). For each gun
position the kernel visits the cells overlapping the bounding box of its cull ball
(:func:`paintnet.sim.deposition.cull_ball`), evaluates the transfer formula — the same
arithmetic as :func:`paintnet.sim.deposition.transfer_rate_um_s` — on their vertices and keeps
the pairs with a non-zero rate, already laid out for Embree (float32 origins, directions and
segment lengths). Two passes (count, then fill) keep it parallel without locks. The all-pairs
numpy reference (:mod:`paintnet.sim.naive`) checks it in the tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from paintnet.sim.deposition import max_depth_mm
from paintnet.sim.params import SprayParams

MAX_CELLS = 4_000_000


@dataclass(frozen=True)
class VoxelGrid:
    """Vertex ids sorted by cell (``order``) with each cell's range ``starts[c]:starts[c+1]``.

    ``vertices`` and ``normals`` are copies in ``order`` so the kernel reads memory in sequence.
    """

    origin: np.ndarray
    cell_mm: float
    dims: np.ndarray
    order: np.ndarray
    starts: np.ndarray
    vertices: np.ndarray
    normals: np.ndarray


def build_grid(vertices: np.ndarray, normals: np.ndarray, cell_mm: float) -> VoxelGrid:
    lo = vertices.min(axis=0)
    span = np.ptp(vertices, axis=0)
    cell = float(cell_mm)
    while np.prod(np.floor(span / cell) + 1) > MAX_CELLS:  # huge part, tiny cone: coarser cells
        cell *= 2
    dims = (np.floor(span / cell) + 1).astype(np.int64)
    ijk = np.minimum(np.floor((vertices - lo) / cell).astype(np.int64), dims - 1)
    cid = (ijk[:, 0] * dims[1] + ijk[:, 1]) * dims[2] + ijk[:, 2]
    order = np.argsort(cid, kind="stable")
    starts = np.searchsorted(cid[order], np.arange(int(np.prod(dims)) + 1))
    return VoxelGrid(
        lo,
        cell,
        dims,
        order.astype(np.int64),
        starts.astype(np.int64),
        np.ascontiguousarray(vertices[order]),
        np.ascontiguousarray(normals[order]),
    )


@numba.njit(cache=True, inline="always")
def _rate(verts, normals, v, g, d, h, R, depth, gaussian, beta, sigma, peak, two_sided):
    vx = verts[v, 0] - g[0]
    vy = verts[v, 1] - g[1]
    vz = verts[v, 2] - g[2]
    axial = vx * d[0] + vy * d[1] + vz * d[2]
    if axial <= 0.0 or axial > depth:
        return 0.0, 0.0
    dot_n = vx * normals[v, 0] + vy * normals[v, 1] + vz * normals[v, 2]
    if two_sided and dot_n > 0.0:
        dot_n = -dot_n
    if dot_n >= 0.0:  # back face (cos γ ≤ 0)
        return 0.0, 0.0
    d2 = vx * vx + vy * vy + vz * vz
    perp2 = d2 - axial * axial
    if perp2 < 0.0:
        perp2 = 0.0
    r = h * math.sqrt(perp2) / axial
    if r > R:
        return 0.0, 0.0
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
    return f * (h / dist) ** 2 * cos_g / cos_b**3, dist


@numba.njit(parallel=True, cache=True)
def _scan(
    verts, normals, nozzles, dirs, centres, radius, g_origin, cell, dims, order, starts,
    h, R, depth, gaussian, beta, sigma, peak, two_sided, eps, shift, offsets, fill,
    out_v, out_k, out_rate, out_org, out_dir, out_len,
):  # fmt: skip
    K = len(nozzles)
    counts = np.zeros(K, dtype=np.int64)
    for k in numba.prange(K):
        lo = np.empty(3, dtype=np.int64)
        hi = np.empty(3, dtype=np.int64)
        empty = False
        for a in range(3):
            lo[a] = max(0, int(math.floor((centres[k, a] - radius - g_origin[a]) / cell)))
            hi[a] = min(dims[a] - 1, int(math.floor((centres[k, a] + radius - g_origin[a]) / cell)))
            if hi[a] < lo[a]:
                empty = True
        if empty:
            continue
        g = nozzles[k]
        d = dirs[k]
        n = 0
        pos = offsets[k] if fill else 0
        for i in range(lo[0], hi[0] + 1):
            for j in range(lo[1], hi[1] + 1):
                base = (i * dims[1] + j) * dims[2]
                # the cells lo[2]..hi[2] of one (i, j) column are contiguous in the sorted order
                for q in range(starts[base + lo[2]], starts[base + hi[2] + 1]):
                    rate, dist = _rate(
                        verts, normals, q, g, d, h, R, depth, gaussian, beta, sigma, peak,
                        two_sided,
                    )  # fmt: skip
                    if rate <= 0.0:
                        continue
                    if fill:
                        out_v[pos] = order[q]
                        out_k[pos] = k
                        out_rate[pos] = rate
                        for a in range(3):
                            out_org[pos, a] = g[a] - shift[a]
                            out_dir[pos, a] = (verts[q, a] - g[a]) / dist
                        out_len[pos] = dist - eps
                        pos += 1
                    n += 1
        counts[k] = n
    return counts


@dataclass(frozen=True)
class Pairs:
    """Painted (vertex, gun position) pairs before occlusion, laid out for Embree."""

    vertex: np.ndarray
    position: np.ndarray
    rate_um_s: np.ndarray
    ray_origin: np.ndarray  # float32, in the occluder's shifted frame
    ray_direction: np.ndarray  # float32 unit
    ray_length: np.ndarray  # float32, distance - ray_eps_mm


def painted_pairs(
    grid: VoxelGrid,
    nozzles: np.ndarray,
    directions: np.ndarray,
    centres: np.ndarray,
    radius: float,
    params: SprayParams,
    shift: np.ndarray,
) -> Pairs:
    """All pairs with a non-zero transfer rate among the gun positions given."""
    scalars = (
        float(params.standoff_mm),
        float(params.footprint_radius_mm),
        float(max_depth_mm(params)),
        params.profile == "gaussian",
        float(params.beta),
        float(params.gaussian_sigma_mm),
        float(params.peak_rate_um_s),
        bool(params.two_sided),
        float(params.ray_eps_mm),
        np.asarray(shift, dtype=np.float64),
    )
    common = (grid.vertices, grid.normals, nozzles, directions, centres, float(radius), grid.origin,
              grid.cell_mm, grid.dims, grid.order, grid.starts, *scalars)  # fmt: skip
    e_i, e_f = np.zeros(0, np.int64), np.zeros(0)
    e_3 = np.zeros((0, 3), np.float32)
    counts = _scan(*common, np.zeros(len(nozzles), np.int64), False,
                   e_i, e_i, e_f, e_3, e_3, np.zeros(0, np.float32))  # fmt: skip
    offsets = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    m = int(counts.sum())
    out = Pairs(
        np.empty(m, np.int64),
        np.empty(m, np.int64),
        np.empty(m),
        np.empty((m, 3), np.float32),
        np.empty((m, 3), np.float32),
        np.empty(m, np.float32),
    )
    if m:
        _scan(*common, offsets, True, out.vertex, out.position, out.rate_um_s, out.ray_origin,
              out.ray_direction, out.ray_length)  # fmt: skip
    return out
