"""Intra-stroke concatenation (paper §IV-C): link unordered λ-segments into strokes.

Segments are nodes of a graph in which each node has at most one outgoing and one incoming
edge. For segment ``k`` the paper's cost of linking it to ``j`` is

    c(k, j) = ‖y^k_λ − y^j_1‖² + ‖(y^k_λ − y^k_{λ−1}) − (y^j_2 − y^j_1)‖²

and ``d_k = min_j c(k, j)`` over the segments ``j ≠ k`` that have no incoming edge yet. Edges are
added in ascending ``d_k`` while ``d_k < τ``. Choices the paper leaves open, fixed here:

* **Space.** Costs are computed in the model's normalised 6-D space
  (:class:`paintnet.geometry.normalize.Normalization`), so τ = 0.15 means the same thing for
  every part of a dataset.
* **Velocity term.** The differences are of whole 6-D poses (position *and* weighted direction),
  as the paper writes them with the same symbols ``y`` as the proximity term: a join must agree in
  the direction of travel and in the rate at which the gun turns.
* **Greedy global order with recomputation.** The globally cheapest admissible edge is accepted
  first; every segment whose best target was just taken (or would now close a cycle) gets its
  ``d_k`` recomputed over the remaining free targets. The fast version keeps each segment's
  candidates (those within τ; ``c(k, j)`` is a squared Euclidean distance between 12-D end and
  start features, screened blockwise with one matrix product) sorted, and uses a heap with lazy
  invalidation: a stale entry is only re-evaluated when it reaches the top, which is exact because
  a segment's ``d_k`` can only grow as targets are taken.
* **No cycles.** An edge ``k → j`` is inadmissible when ``j`` is the head of ``k``'s own chain
  (union-find), so every chain is a simple path with a first and last segment.
* **Merging.** The ``overlap`` poses shared by consecutive segments (1 in the paper) are averaged;
  averaged directions are re-normalised to length ``weight_orient``.
* **Nothing is dropped.** Every segment ends up in exactly one stroke; unjoined segments are
  strokes of their own. Strokes are returned in the order of their first segment's index.
"""

from __future__ import annotations

import heapq
import logging
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from paintnet.conventions import WEIGHT_ORIENT
from paintnet.errors import InputError
from paintnet.geometry.normalize import Normalization
from paintnet.program import Program

log = logging.getLogger(__name__)

DEFAULT_TAU: float = 0.15
"""The paper's threshold on ``d_k`` (normalised units, squared)."""


def link_features(segments: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """12-D end features ``[y_λ, y_λ − y_{λ−1}]`` and start features ``[y_1, y_2 − y_1]``.

    ``c(k, j)`` is the squared Euclidean distance between ``end[k]`` and ``start[j]``.
    """
    s = _check_segments(segments)
    end = np.concatenate([s[:, -1], s[:, -1] - s[:, -2]], axis=1)
    start = np.concatenate([s[:, 0], s[:, 1] - s[:, 0]], axis=1)
    return end, start


def link_costs(end: np.ndarray, start: np.ndarray) -> np.ndarray:
    """``c(k, j)`` for paired rows of end and start features (the one formula both versions use)."""
    return ((end - start) ** 2).sum(axis=-1)


def _check_segments(segments: np.ndarray) -> np.ndarray:
    s = np.asarray(segments, dtype=np.float64)
    if s.ndim != 3 or s.shape[2] != 6:
        raise ValueError(f"segments must have shape (S, L, 6), got {s.shape}")
    if s.shape[0] and s.shape[1] < 2:
        raise ValueError(f"segments need at least 2 poses each (λ ≥ 2), got {s.shape[1]}")
    if not np.isfinite(s).all():
        raise ValueError("segments contain NaN or infinite values")
    return s


class _Chains:
    """Union-find over segments plus the head (first segment) of each set's chain.

    Plain Python lists: the greedy loop touches single elements, where lists beat numpy.
    """

    def __init__(self, n: int) -> None:
        self.parent = list(range(n))
        self.head = list(range(n))

    def find(self, a: int) -> int:
        parent = self.parent
        root = a
        while parent[root] != root:
            root = parent[root]
        while parent[a] != root:
            parent[a], a = root, parent[a]
        return root

    def chain_head(self, k: int) -> int:
        return self.head[self.find(k)]

    def would_cycle(self, k: int, j: int) -> bool:
        """``k → j`` closes a cycle iff ``j`` heads the chain ``k`` ends."""
        return self.head[self.find(k)] == j

    def link(self, k: int, j: int) -> None:
        rk, rj = self.find(k), self.find(j)
        self.parent[rj] = rk  # the merged chain keeps k's head


class _Candidates:
    """Each segment's cheapest link targets, sorted by (cost, j), refilled exactly on demand.

    Initially the ``m`` nearest start features of every end feature (k-d tree, a hair wider than
    √τ) with exact costs from :func:`link_costs`. When the list is cut at ``m``, a target left out
    costs at least ``limit[k]`` (the m-th tree distance squared, minus rounding), so a listed
    target is only trusted below that; past it the row is recomputed exactly over all targets.
    """

    def __init__(self, end: np.ndarray, start: np.ndarray, tau: float, m: int = 16) -> None:
        self.end, self.start, self.tau = end, start, tau
        n = len(end)
        m = min(m, n)
        bound = np.sqrt(tau) * (1.0 + 1e-9) + 1e-12
        dist, idx = cKDTree(start).query(end, k=m, distance_upper_bound=bound)
        dist, idx = dist.reshape(n, m), idx.reshape(n, m)
        valid = (idx < n) & (idx != np.arange(n)[:, None])
        idx = np.where(valid, idx, 0)
        cost = np.where(valid, link_costs(end[:, None, :], start[idx]), np.inf)
        cost[cost >= tau] = np.inf
        order = np.lexsort((idx, cost), axis=1)
        cost = np.take_along_axis(cost, order, axis=1)
        count = np.isfinite(cost).sum(axis=1)
        jj = np.take_along_axis(idx, order, axis=1).tolist()
        cc = cost.tolist()
        self.j: list[list[int]] = [row[:c] for row, c in zip(jj, count.tolist())]
        self.c: list[list[float]] = [row[:c] for row, c in zip(cc, count.tolist())]
        self.ptr = [0] * n
        limit = np.full(n, np.inf)
        full = np.isfinite(dist[:, -1])
        limit[full] = dist[full, -1] ** 2 * (1.0 - 1e-9) - 1e-12
        self.limit: list[float] = limit.tolist()

    def best(self, k: int, has_in: list[bool], head: int) -> tuple[float, int] | None:
        """Cheapest target ``j`` of ``k`` with no incoming edge, ``j ≠ k``, ``j ≠ head``."""
        while True:
            js, cs, p = self.j[k], self.c[k], self.ptr[k]
            stop = len(js)
            while p < stop and (has_in[js[p]] or js[p] == head):
                p += 1
            self.ptr[k] = p
            if p < stop and cs[p] < self.limit[k]:
                return cs[p], js[p]
            if self.limit[k] == np.inf:
                return None
            # The list was cut and is used up: recompute the row exactly over all free targets.
            free = ~np.asarray(has_in, dtype=bool)
            free[[k, head]] = False
            jn = np.flatnonzero(free)
            cn = link_costs(self.end[k], self.start[jn])
            keep = cn < self.tau
            jn, cn = jn[keep], cn[keep]
            order = np.lexsort((jn, cn))
            self.j[k], self.c[k], self.ptr[k] = jn[order].tolist(), cn[order].tolist(), 0
            self.limit[k] = np.inf


def link_segments(
    segments: np.ndarray, tau: float = DEFAULT_TAU, candidates: int = 16
) -> np.ndarray:
    """The accepted edges as ``next_seg`` ``(S,)``: the successor of each segment, or −1.

    Greedy global order (cheapest admissible edge first) with lazy re-evaluation on a heap; see
    the module docstring. Ties are broken by the smaller ``k``, then the smaller ``j``.
    ``candidates`` (targets kept per segment before an exact refill) only changes the speed.
    """
    end, start = link_features(segments)
    n = len(end)
    nxt = [-1] * n
    if n < 2:
        return np.asarray(nxt, dtype=np.int64)
    cand = _Candidates(end, start, float(tau), max(1, int(candidates)))
    has_in = [False] * n
    chains = _Chains(n)
    heap = []
    for k in range(n):
        b = cand.best(k, has_in, k)
        if b is not None:
            heap.append((b[0], k, b[1]))
    heapq.heapify(heap)
    while heap:
        c, k, j = heapq.heappop(heap)
        if has_in[j] or chains.would_cycle(k, j):
            # Stale: k's best target was taken (or now closes a cycle); re-evaluate and push back.
            b = cand.best(k, has_in, chains.chain_head(k))
            if b is not None:
                heapq.heappush(heap, (b[0], k, b[1]))
            continue
        nxt[k] = j
        has_in[j] = True
        chains.link(k, j)
    return np.asarray(nxt, dtype=np.int64)


def link_segments_slow(segments: np.ndarray, tau: float = DEFAULT_TAU) -> np.ndarray:
    """The obvious O(S³) version of :func:`link_segments`, for tests: rescan all pairs each step."""
    end, start = link_features(segments)
    n = len(end)
    nxt = np.full(n, -1, dtype=np.int64)
    cost = link_costs(end[:, None, :], start[None, :, :])
    has_in = np.zeros(n, dtype=bool)
    chains = _Chains(n)
    for _ in range(n):
        masked = cost.copy()
        masked[nxt >= 0, :] = np.inf  # k already has an outgoing edge
        masked[:, has_in] = np.inf  # j already has an incoming edge
        np.fill_diagonal(masked, np.inf)
        for k in range(n):  # k -> head of k's own chain would close a cycle
            masked[k, chains.chain_head(k)] = np.inf
        kj = np.unravel_index(int(np.argmin(masked)), masked.shape)  # ties: smallest k, then j
        k, j = int(kj[0]), int(kj[1])
        if not masked[k, j] < tau:
            break
        nxt[k] = j
        has_in[j] = True
        chains.link(int(k), int(j))
    return nxt


def chains_from_links(next_seg: np.ndarray) -> list[np.ndarray]:
    """Follow ``next_seg`` from every segment without a predecessor; chains ordered by head."""
    nxt = np.asarray(next_seg, dtype=np.int64)
    has_in = np.zeros(len(nxt), dtype=bool)
    has_in[nxt[nxt >= 0]] = True
    chains = []
    for h in np.flatnonzero(~has_in):
        chain = [int(h)]
        while nxt[chain[-1]] >= 0:
            chain.append(int(nxt[chain[-1]]))
        chains.append(np.array(chain, dtype=np.int64))
    if sum(len(c) for c in chains) != len(nxt):  # cannot happen: link_segments forbids cycles
        raise RuntimeError("segment links contain a cycle")
    return chains


def merge_chain(
    segments: np.ndarray, chain: np.ndarray, overlap: int = 1, weight_orient: float = WEIGHT_ORIENT
) -> np.ndarray:
    """Poses of one chain: consecutive segments share ``overlap`` poses, which are averaged.

    Averaged directions are rescaled to length ``weight_orient`` (the normalised-space length of
    a unit direction), so merging never shortens a direction.
    """
    segs = np.asarray(segments, dtype=np.float64)[np.asarray(chain)]
    lam = segs.shape[1]
    if not 0 <= overlap < lam:
        raise ValueError(f"overlap must be in [0, λ={lam}), got {overlap}")
    if len(segs) == 1 or overlap == 0:
        return segs.reshape(-1, 6).copy()
    step = lam - overlap
    n = step * (len(segs) - 1) + lam
    total = np.zeros((n, 6))
    count = np.zeros(n)
    for i, s in enumerate(segs):
        total[i * step : i * step + lam] += s
        count[i * step : i * step + lam] += 1
    out = total / count[:, None]
    shared = count > 1
    d = out[shared, 3:6]
    norm = np.linalg.norm(d, axis=1, keepdims=True)
    out[shared, 3:6] = d * (weight_orient / np.where(norm > 1e-12, norm, 1.0))
    return out


def join_segment_chains(segments: np.ndarray, tau: float = DEFAULT_TAU) -> list[np.ndarray]:
    """The chains (segment indices in stroke order) that :func:`join_segments` merges."""
    return chains_from_links(link_segments(segments, tau))


def join_segments(
    segments: np.ndarray,
    tau: float = DEFAULT_TAU,
    weight_orient: float = WEIGHT_ORIENT,
    overlap: int = 1,
) -> list[np.ndarray]:
    """Concatenate normalised segments ``(S, L, 6)`` into strokes, each ``(n_i, 6)`` normalised."""
    segs = _check_segments(segments)
    chains = join_segment_chains(segs, tau)
    log.debug("joined %d segments into %d strokes (tau=%g)", len(segs), len(chains), tau)
    return [merge_chain(segs, c, overlap, weight_orient) for c in chains]


def segments_from_program(program: Program, source: str | Path | None = None) -> np.ndarray:
    """The ``(S, λ, 6)`` segments of a program with one stroke per segment (what predict writes).

    Raises :class:`InputError` naming ``source`` unless every stroke has the same length λ ≥ 2.
    """
    if program.num_strokes == 0:
        raise InputError("no segments to join", source)
    lengths = program.stroke_lengths
    lam = int(lengths[0])
    bad = np.flatnonzero(lengths != lam)
    if len(bad):
        sid = int(program.stroke_ids[bad[0]])
        raise InputError(
            f"every stroke must be one segment of the same length; stroke {sid} has "
            f"{int(lengths[bad[0]])} poses, stroke {int(program.stroke_ids[0])} has {lam}",
            source,
        )
    if lam < 2:
        raise InputError(f"segments need at least 2 poses each, these have {lam}", source)
    return program.poses.reshape(program.num_strokes, lam, 6)


def join_program(
    segment_program: Program,
    normalization: Normalization,
    tau: float = DEFAULT_TAU,
    overlap: int = 1,
    source: str | Path | None = None,
) -> Program:
    """Join a program whose strokes are single segments (mm) into strokes (mm).

    ``normalization`` defines the space in which τ is measured (the part's, as the model saw it).
    Output stroke ids are 0, 1, … in the order of each stroke's first input segment.
    """
    segs_mm = segments_from_program(segment_program, source)
    segs = normalization.poses_to_model(segs_mm)
    strokes = join_segments(segs, tau, normalization.weight_orient, overlap)
    return Program.from_strokes([normalization.poses_from_model(s) for s in strokes])
