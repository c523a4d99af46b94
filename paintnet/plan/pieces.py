"""Strokes cut into pieces of about ``piece_mm``: the units whose speeds completion chooses.

One speed per stroke cannot level a stroke that crosses both bare and over-painted ground: the
whole stroke is slowed for its worst stretch. Completion therefore gives every piece of a
stroke its own film multiplier ``u = v_ref / v`` and ties neighbouring pieces of one stroke to
within a speed ratio (the robot cannot jump between speeds, and a painter's stroke changes pace
smoothly). The program keeps whole strokes; its timing carries one speed per pose
(``Timing.per_pose_speed``), so the simulator, the exporters and the robot check see exactly
the speeds chosen here.

Pieces are ``(a, b)`` pose ranges of their stroke: intervals ``a … b-1`` (poses ``a … b``), so
consecutive pieces share one pose and together hold every interval of the stroke once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse


@dataclass(frozen=True)
class Pieces:
    """The pieces of a list of strokes: ``stroke`` ``(P,)`` owner, ``start``/``stop`` ``(P,)``
    pose range (``stop`` inclusive), ``links`` ``(M, 2)`` consecutive pieces of one stroke."""

    stroke: np.ndarray
    start: np.ndarray
    stop: np.ndarray
    links: np.ndarray

    @property
    def num_pieces(self) -> int:
        return len(self.stroke)

    def poses(self, strokes: list[np.ndarray]) -> list[np.ndarray]:
        """Each piece's poses (views)."""
        return [
            strokes[k][a : b + 1]
            for k, a, b in zip(
                self.stroke.tolist(), self.start.tolist(), self.stop.tolist(), strict=True
            )
        ]

    def pose_speeds(self, strokes: list[np.ndarray], piece_speeds: np.ndarray) -> list[np.ndarray]:
        """Per stroke, the speed of the interval leaving each pose (the last pose: the speed it
        arrives at), from one speed per piece."""
        v = np.asarray(piece_speeds, dtype=np.float64)
        return [
            span_speeds(self.start[mine], self.stop[mine], v[mine])
            for mine in (np.flatnonzero(self.stroke == k) for k in range(len(strokes)))
        ]


def span_speeds(start: np.ndarray, stop: np.ndarray, speeds: np.ndarray) -> np.ndarray:
    """Per-pose speeds (``Timing.per_pose_speed``'s convention) of consecutive pieces of one
    stroke, ``start[0] … stop[-1]`` (pieces in order, each sharing its first pose with the
    previous one's last): each piece's speed on its intervals, the last pose arriving at the
    last piece's."""
    a = int(start[0])
    v = np.empty(int(stop[-1]) - a + 1)
    for lo, hi, s in zip(start.tolist(), stop.tolist(), speeds.tolist(), strict=True):
        v[lo - a : hi - a] = s
    v[-1] = speeds[-1]
    return v


def cut_pieces(strokes: list[np.ndarray], piece_mm: float) -> Pieces:
    """Cut every stroke (``(n, 6)``, ``n ≥ 2``) at the poses nearest multiples of ``piece_mm``
    of arc length; every piece holds at least one interval, a stroke shorter than ``1.5 ·
    piece_mm`` is one piece."""
    owner: list[int] = []
    start: list[int] = []
    stop: list[int] = []
    links: list[tuple[int, int]] = []
    for k, s in enumerate(strokes):
        step = np.linalg.norm(np.diff(s[:, :3], axis=0), axis=1)
        cum = np.concatenate([[0.0], np.cumsum(step)])
        total = float(cum[-1])
        n = max(1, int(round(total / piece_mm)))
        cuts = np.searchsorted(cum, np.arange(1, n) * total / n)
        bounds = np.unique(np.concatenate([[0], cuts, [len(s) - 1]]))
        first = len(owner)
        for a, b in zip(bounds[:-1], bounds[1:], strict=True):
            owner.append(k)
            start.append(int(a))
            stop.append(int(b))
        links += [(j, j + 1) for j in range(first, len(owner) - 1)]
    return Pieces(
        np.asarray(owner, dtype=np.int64),
        np.asarray(start, dtype=np.int64),
        np.asarray(stop, dtype=np.int64),
        np.asarray(links, dtype=np.int64).reshape(-1, 2),
    )


def link_rows(links: np.ndarray | None, n: int, ratio: float) -> sparse.csr_matrix | None:
    """Rows ``u_j − r·u_i ≤ 0`` and ``u_i − r·u_j ≤ 0`` for every link ``(i, j)``: neighbouring
    pieces within ``r`` of each other's speed (``u`` is inverse speed; a dropped stroke has all
    its pieces at 0, which the rows allow)."""
    if links is None or len(links) == 0:
        return None
    i, j = links[:, 0], links[:, 1]
    m = len(links)
    r = np.arange(2 * m)
    rows = np.concatenate([r[:m], r[:m], r[m:], r[m:]])
    cols = np.concatenate([j, i, i, j])
    vals = np.concatenate([np.ones(m), np.full(m, -ratio), np.ones(m), np.full(m, -ratio)])
    return sparse.csr_matrix((vals, (rows, cols)), shape=(2 * m, n))


def reverse_pose_speeds(v: np.ndarray) -> np.ndarray:
    """Per-pose speeds of a stroke run backwards: the intervals' speeds reversed, the new last
    pose arriving at the old first interval's speed."""
    v = np.asarray(v, dtype=np.float64)
    if len(v) < 2:
        return v.copy()
    w = v[:-1]
    return np.append(w[::-1], w[0])
