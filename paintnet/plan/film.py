"""The film as a linear function of stroke speeds: one sparse column per stroke.

Film is linear in the time the gun spends at each position, and a stroke travelled at speed
``v`` spends ``1/v`` seconds per mm. So with every stroke simulated once at a reference speed
``v_ref``, the film of *any* per-stroke re-timing is ``A @ (v_ref / v)``, where column ``k`` of
``A`` is stroke ``k``'s film at ``v_ref``. Completion solves for speeds on this operator instead
of re-running the simulator per trial; the simulator (:func:`paintnet.sim.simulate_part`) then
checks the final program. The columns are computed with the simulator's own kernel, cull ball
and Embree occlusion, so ``A @ u`` equals ``simulate_thickness`` under
``Timing.per_stroke_speed`` up to float rounding (tested).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse

from paintnet.program import Program, Timing
from paintnet.sim.deposition import cull_ball
from paintnet.sim.kernels import build_grid, painted_pairs
from paintnet.sim.params import SprayParams
from paintnet.sim.path import gun_samples
from paintnet.sim.surface import Surface

POSITIONS_PER_CHUNK = 512


@dataclass(frozen=True, eq=False)
class StrokeFilms:
    """``matrix`` ``(V, S)`` csc: film (µm) of each stroke at ``ref_speed_mm_s``; path lengths."""

    matrix: sparse.csc_matrix
    ref_speed_mm_s: float
    lengths_mm: np.ndarray

    def film_um(self, speeds_mm_s: np.ndarray) -> np.ndarray:
        """Film per evaluation vertex with stroke ``k`` at ``speeds_mm_s[k]`` (``inf``: off)."""
        u = self.ref_speed_mm_s / np.asarray(speeds_mm_s, dtype=np.float64)
        return np.asarray(self.matrix @ u).ravel()


class FilmOperator:
    """Builds :class:`StrokeFilms` on one surface (the voxel grid is built once)."""

    def __init__(self, surface: Surface, params: SprayParams):
        self.surface = surface
        self.params = params
        c, self.radius = cull_ball(params)
        self.c = c
        self.grid = build_grid(surface.vertices, surface.normals, 0.5 * self.radius)

    def stroke_films(self, program: Program, ref_speed_mm_s: float | None = None) -> StrokeFilms:
        params = self.params
        v_ref = float(ref_speed_mm_s or params.gun_speed_mm_s)
        nv = self.surface.num_vertices
        ns = program.num_strokes
        lengths = program.stroke_path_lengths_mm()
        rows, cols, vals = [], [], []
        samples, owner = [], []
        timing = Timing.constant_speed(v_ref)
        for k, stroke in enumerate(program.strokes()):
            g = gun_samples(Program.from_strokes([stroke]), params, timing)
            samples.append(g)
            owner.append(np.full(len(g), k, dtype=np.int64))
        if not samples:
            return StrokeFilms(sparse.csc_matrix((nv, 0)), v_ref, lengths)
        pts = np.concatenate([g.points for g in samples])
        dirs = np.ascontiguousarray(np.concatenate([g.directions for g in samples]))
        dt = np.concatenate([g.dt_s for g in samples])
        who = np.concatenate(owner)
        nozzles = pts - params.standoff_mm * dirs
        centres = nozzles + self.c * dirs
        shift = self.surface.occluder.origin
        for lo in range(0, len(dt), POSITIONS_PER_CHUNK):
            sl = slice(lo, lo + POSITIONS_PER_CHUNK)
            pairs = painted_pairs(
                self.grid, nozzles[sl], dirs[sl], centres[sl], self.radius, params, shift
            )
            rate = pairs.rate_um_s
            if params.occlusion and len(rate):
                blocked = self.surface.occluder.blocked_shifted(
                    pairs.ray_origin, pairs.ray_direction, pairs.ray_length
                )
                rate = np.where(blocked, 0.0, rate)
            pos = pairs.position + lo
            # one entry per (stroke, vertex) in the chunk: the pairs are ~30x the matrix's
            # non-zeros (every gun position of a stroke paints the same vertices), so keeping
            # them all until the end made memory follow the pairs, not the matrix
            key = who[pos] * nv + pairs.vertex
            uniq, inv = np.unique(key, return_inverse=True)
            rows.append(uniq % nv)
            cols.append(uniq // nv)
            vals.append(np.bincount(inv, rate * dt[pos], minlength=len(uniq)))
        m = sparse.coo_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(nv, ns)
        ).tocsc()
        m.eliminate_zeros()
        return StrokeFilms(m, v_ref, lengths)
