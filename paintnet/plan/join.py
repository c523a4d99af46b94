"""Strokes as an expert writes them: added passes joined into serpentines and onto the sketch.

Completion lays added passes as parallel bands, each its own stroke; on a robot every stroke
is an approach, a retract and an air move. An expert runs neighbouring bands as one serpentine
stroke, turning beyond the part's edge, and carries a stroke on where it left off. After the
speeds are chosen, the kept strokes are joined greedily, nearest ends first, when

* at least one of the two is an added pass, or both are consecutive pieces of one sketch
  stroke that refine cut where poses dropped (the given program's strokes are never joined to
  each other: the plan keeps its sketch's stroke structure and order),
* the gap between the end of one and the start of the other is at most ``max_gap_mm``, both
  spray within ``max_turn_deg`` of each other there,
* and every pose of the connection (the gun sweeping on, directions interpolated) passes the
  plan's clearance check. A turn between bands running against each other first goes
  ``turn_out_mm`` further out beyond both ends (the passes already run past the patch's
  edge), so the turn sprays past the part rather than over-painting its rim.

Added passes may be run either way round; a chain holding sketch poses keeps its direction.
The plan then re-times the joined strokes with their turns (:func:`paintnet.plan.complete.retime`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from paintnet.geometry.poses import unit_rows
from paintnet.plan.pieces import reverse_pose_speeds


@dataclass
class Chain:
    """One stroke of the joined program: poses, per-pose speeds, per-pose origin."""

    poses: np.ndarray
    speeds: np.ndarray
    from_sketch: np.ndarray
    first: int
    """Index of the earliest input stroke in it (the order of sketch strokes)."""
    ends: tuple[int, int] = (-1, -1)
    """Input index of the stroke at its head and at its tail."""

    @property
    def has_sketch(self) -> bool:
        return bool(self.from_sketch.any())

    def reversed(self) -> Chain:
        return Chain(
            self.poses[::-1].copy(),
            reverse_pose_speeds(self.speeds),
            self.from_sketch[::-1].copy(),
            self.first,
            (self.ends[1], self.ends[0]),
        )


def _tangent(poses: np.ndarray, at_end: bool, reach_mm: float = 30.0) -> np.ndarray:
    """Unit travel direction at the stroke's end (or start), over about ``reach_mm``."""
    p = poses[:, :3] if at_end else poses[::-1, :3]
    step = np.linalg.norm(np.diff(p, axis=0), axis=1)
    back = np.cumsum(step[::-1])
    k = min(int(np.searchsorted(back, reach_mm)) + 1, len(p) - 1)
    t = p[-1] - p[-1 - k] if k > 0 else np.zeros(3)
    n = float(np.linalg.norm(t))
    t = t / n if n > 1e-9 else t
    return t if at_end else -t


def _connection(a: np.ndarray, b: np.ndarray, step_mm: float, out_mm: float) -> np.ndarray:
    """Poses strictly between the last pose of ``a`` and the first of ``b``: straight on for a
    continuation; for a turn (the two run against each other), out ``out_mm`` beyond both ends
    first, so the turn sprays past the part's edge rather than on it."""
    p0, p1 = a[-1], b[0]
    ta, tb = _tangent(a, True), _tangent(b, False)
    corners = [p0, p1]
    if float(ta @ tb) < -0.5 and out_mm > 0:
        q0, q1 = p0.copy(), p1.copy()
        q0[:3] += out_mm * ta
        q1[:3] -= out_mm * tb
        corners = [p0, q0, q1, p1]
    parts = []
    for u, v in zip(corners[:-1], corners[1:], strict=True):
        n = max(1, int(math.ceil(float(np.linalg.norm(v[:3] - u[:3])) / step_mm)))
        t = (np.arange(1, n + 1) / n)[:, None]
        seg = u + t * (v - u)
        seg[:, 3:] = unit_rows(seg[:, 3:])
        parts.append(seg)
    return np.concatenate(parts)[:-1]  # without p1 itself


def _chain(seq, strokes, speeds, sketch, turn_speed_mm_s) -> Chain:
    """The chain of strokes ``seq`` (stroke, run forwards, connection to the next)."""
    poses, v, origin = [], [], []
    for i, (k, fwd, conn) in enumerate(seq):
        s = np.asarray(strokes[k]) if fwd else np.asarray(strokes[k])[::-1]
        sv = np.asarray(speeds[k], dtype=np.float64)
        sv = sv if fwd else reverse_pose_speeds(sv)
        last = i == len(seq) - 1
        poses.append(s)
        origin.append(np.full(len(s), bool(sketch[k])))
        if last:
            v.append(sv)
            break
        c = conn if conn is not None else np.zeros((0, 6))
        v.append(np.concatenate([sv[:-1], np.full(len(c) + 1, turn_speed_mm_s)]))
        poses.append(c)
        origin.append(np.zeros(len(c), dtype=bool))
    ks = [k for k, _, _ in seq]
    return Chain(
        np.concatenate(poses), np.concatenate(v), np.concatenate(origin), min(ks), (ks[0], ks[-1])
    )


def join_strokes(
    strokes: list[np.ndarray],
    speeds: list[np.ndarray],
    added: np.ndarray,
    clear: Callable[[np.ndarray, np.ndarray], np.ndarray],
    max_gap_mm: float,
    step_mm: float,
    turn_speed_mm_s: float,
    max_turn_deg: float = 30.0,
    turn_out_mm: float = 50.0,
    source_ids: np.ndarray | None = None,
) -> list[Chain]:
    """Joined strokes (module docstring): the chains holding sketch poses first, in the order
    of their earliest stroke, then the chains of added passes only.

    ``clear(points, dirs) -> (n,) bool``: the plan's pose check for the connection poses;
    ``source_ids``: the sketch stroke each input stroke came from (-1: added) — two sketch
    pieces are joined only when they are consecutive pieces of one sketch stroke (refine cut
    it where poses dropped), run on in its direction.
    """
    from scipy.spatial import cKDTree

    n = len(strokes)
    src = np.full(n, -1) if source_ids is None else np.asarray(source_ids)
    sketch = ~np.asarray(added, dtype=bool)
    # end 2k: the head of stroke k, 2k + 1: its tail
    ends = np.array([[s[0], s[-1]] for s in strokes]).reshape(-1, 6) if n else np.zeros((0, 6))
    pairs = cKDTree(ends[:, :3]).query_pairs(max_gap_mm, output_type="ndarray") if n else []
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    a, b = pairs[:, 0] // 2, pairs[:, 1] // 2
    cos = np.einsum("ij,ij->i", unit_rows(ends[pairs[:, 0], 3:]), unit_rows(ends[pairs[:, 1], 3:]))
    keep = (a != b) & (cos >= math.cos(math.radians(max_turn_deg)))
    # two sketch strokes only as consecutive pieces of one sketch stroke: tail k -> head k + 1
    both = sketch[a] & sketch[b]
    lo_end = np.minimum(pairs[:, 0], pairs[:, 1])
    hi_end = np.maximum(pairs[:, 0], pairs[:, 1])
    again = (hi_end == lo_end + 1) & (lo_end % 2 == 1) & (src[a] == src[b]) & (src[a] >= 0)
    keep &= ~both | again
    pairs, a, b = pairs[keep], a[keep], b[keep]
    gap = np.linalg.norm(ends[pairs[:, 0], :3] - ends[pairs[:, 1], :3], axis=1)
    # ties (bands at one spacing) go to neighbours in the input order, earliest first, so the
    # bands of a patch (laid in offset order) join in sequence: a serpentine started at both
    # ends at once can dead-end with both of its ends on one side
    cost = gap + 1e-3 * np.minimum(np.abs(a - b), 1000) + 1e-7 * np.minimum(a, b)
    parent = list(range(n))
    # per component: the sketch stroke its sketch pieces come from (-2: none; a sketch stroke
    # of unknown origin is its own)
    comp_src = [(int(src[k]) if src[k] >= 0 else -3 - k) if sketch[k] else -2 for k in range(n)]

    def root(k: int) -> int:
        while parent[k] != k:
            parent[k] = parent[parent[k]]
            k = parent[k]
        return k

    def oriented(k: int, end: int, leaving: bool) -> np.ndarray:
        """Stroke k run so that it leaves (or enters) by ``end`` (0 head, 1 tail)."""
        s = np.asarray(strokes[k])
        return s if (end == 1) == leaving else s[::-1]

    link: dict[int, tuple[int, np.ndarray]] = {}  # end -> (other end, connection from it)
    for e1, e2 in pairs[np.argsort(cost, kind="stable")].tolist():
        if e1 in link or e2 in link:
            continue
        k1, k2 = e1 // 2, e2 // 2
        r1, r2 = root(k1), root(k2)
        if r1 == r2:
            continue  # a cycle
        s1, s2 = comp_src[r1], comp_src[r2]
        if s1 != -2 and s2 != -2 and s1 != s2:
            continue  # one chain holds the strokes of one sketch stroke at most
        if sketch[k1] and sketch[k2] and not (e1 % 2 == 1 and e2 == e1 + 1):
            continue
        conn = _connection(oriented(k1, e1 % 2, True), oriented(k2, e2 % 2, False), step_mm,
                           turn_out_mm)  # fmt: skip
        if len(conn) and not clear(conn[:, :3], conn[:, 3:]).all():
            continue
        link[e1], link[e2] = (e2, conn), (e1, conn[::-1])
        parent[r2] = r1
        comp_src[r1] = s1 if s1 != -2 else s2
    chains = []
    seen = np.zeros(n, dtype=bool)
    starts = [e for e in range(2 * n) if e not in link] + list(range(2 * n))  # cycles: none
    for e in starts:
        k = e // 2
        if seen[k]:
            continue
        seq = []  # (stroke, entered by its head) and the connection leaving it
        end = e
        while True:
            k = end // 2
            seen[k] = True
            out_end = end ^ 1
            nxt = link.get(out_end)
            seq.append((k, end % 2 == 0, nxt[1] if nxt else None))
            if nxt is None or seen[nxt[0] // 2]:
                break
            end = nxt[0]
        chain = _chain(seq, strokes, speeds, sketch, turn_speed_mm_s)
        if chain.has_sketch and any(sketch[k] and not fwd for k, fwd, _ in seq):
            chain = chain.reversed()  # walked against the sketch's direction
        chains.append(chain)
    chains.sort(key=lambda c: (not c.has_sketch, c.first))
    return chains
