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
    src = np.full(len(strokes), -1) if source_ids is None else np.asarray(source_ids)
    chains = [
        Chain(np.asarray(s), np.asarray(v, dtype=np.float64), np.full(len(s), not a), k, (k, k))
        for k, (s, v, a) in enumerate(zip(strokes, speeds, added, strict=True))
    ]
    cos_turn = math.cos(math.radians(max_turn_deg))
    refused: set[tuple[int, int, int, int]] = set()
    while len(chains) > 1:
        # ends of every chain run forwards (0) or backwards (1): exit and entry poses
        heads = np.array([c.poses[0] for c in chains])
        tails = np.array([c.poses[-1] for c in chains])
        exit_ = np.stack([tails, heads])  # (2, n, 6)
        entry = np.stack([heads, tails])
        sk = np.array([c.has_sketch for c in chains])
        n = len(chains)
        # gap[fa, fb, i, j]: chain i (orientation fa) then chain j (orientation fb)
        gap = np.linalg.norm(exit_[:, None, :, None, :3] - entry[None, :, None, :, :3], axis=4)
        cos = np.einsum("aixk,bjyk->abij", exit_[:, :, None, 3:], entry[:, :, None, 3:])
        ok = (gap <= max_gap_mm) & (cos >= cos_turn)
        ok &= ~np.eye(n, dtype=bool)[None, None]
        # two sketch chains only as consecutive pieces of one sketch stroke, forwards
        tails = np.array([c.ends[1] for c in chains])
        heads = np.array([c.ends[0] for c in chains])
        again = (src[tails][:, None] == src[heads][None, :]) & (src[tails][:, None] >= 0)
        again &= heads[None, :] == tails[:, None] + 1
        both = sk[:, None] & sk[None, :]
        ok[0, 0] &= ~both | again
        ok[1] &= ~both[None]
        ok[:, 1] &= ~both[None]
        ok[1][:, sk] = False  # a chain with sketch poses keeps its direction
        ok[:, 1][:, :, sk] = False
        for key in refused:
            fa, fb, i, j = key
            if i < n and j < n:
                ok[fa, fb, i, j] = False
        if not ok.any():
            break
        # ties (bands at one spacing) go to neighbours in the input order, earliest first, so
        # the bands of a patch (laid in offset order) join in sequence: a serpentine that is
        # started at both ends at once can dead-end with both of its ends on one side
        tail_id = np.array([[c.ends[1] for c in chains], [c.ends[0] for c in chains]])
        head_id = np.array([[c.ends[0] for c in chains], [c.ends[1] for c in chains]])
        skip = np.abs(tail_id[:, None, :, None] - head_id[None, :, None, :])
        tie = 1e-3 * np.minimum(skip, 1000) + 1e-7 * tail_id[:, None, :, None]
        g = np.where(ok, gap + tie, np.inf)
        fa, fb, i, j = (int(x) for x in np.unravel_index(int(np.argmin(g)), g.shape))
        a = chains[i].reversed() if fa else chains[i]
        b = chains[j].reversed() if fb else chains[j]
        link = _connection(a.poses, b.poses, step_mm, turn_out_mm)
        if len(link) and not clear(link[:, :3], link[:, 3:]).all():
            refused.add((fa, fb, i, j))
            continue
        merged = Chain(
            np.concatenate([a.poses, link, b.poses]),
            np.concatenate([a.speeds[:-1], np.full(len(link) + 1, turn_speed_mm_s), b.speeds]),
            np.concatenate([a.from_sketch, np.zeros(len(link), dtype=bool), b.from_sketch]),
            min(a.first, b.first),
            (a.ends[0], b.ends[1]),
        )
        chains = [c for k, c in enumerate(chains) if k not in (i, j)] + [merged]
        refused = set()  # indices moved
    chains.sort(key=lambda c: (not c.has_sketch, c.first))
    return chains
