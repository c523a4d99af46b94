"""λ-segments: cutting strokes into runs of ``lambda_points`` poses that overlap by ``overlap``.

Reference §2.6 / paper §IV-A. With overlap ``o > 0`` a stroke of ``n`` poses gives
``floor((n − λ)/(λ − o)) + 1`` segments starting at ``i·(λ − o)``; the tail that does not fill a
segment is dropped. With ``o = 0`` it gives ``floor(n/λ)`` segments, centred in the stroke.
Strokes shorter than λ give no segment; they are *reported* (their indices returned and
logged), and the segments keep the original 0-based stroke indices — nothing is renumbered.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

log = logging.getLogger(__name__)


def k_star(num_poses: int, lambda_points: int, overlap: int) -> int:
    """The paper's output segment count K* for ``num_poses`` predicted poses."""
    _check(lambda_points, overlap)
    if num_poses < lambda_points:
        return 0
    if overlap > 0:
        return (num_poses - lambda_points) // (lambda_points - overlap) + 1
    return num_poses // lambda_points


def segments_per_stroke(n: int, lambda_points: int, overlap: int) -> int:
    """Number of segments one stroke of ``n`` poses gives."""
    return k_star(n, lambda_points, overlap)


def _check(lambda_points: int, overlap: int) -> None:
    if lambda_points < 1:
        raise ValueError(f"lambda_points must be >= 1, got {lambda_points}")
    if not 0 <= overlap < lambda_points:
        raise ValueError(f"overlap must be in [0, lambda_points), got {overlap}")


@dataclass(frozen=True, eq=False)
class SegmentSet:
    """Segments of one program: ``segments`` ``(S, L, 6)``, ``stroke_index`` ``(S,)``."""

    segments: np.ndarray
    stroke_index: np.ndarray
    dropped_strokes: tuple[int, ...] = ()
    """0-based indices of strokes shorter than λ, which gave no segment."""

    @property
    def num_segments(self) -> int:
        return len(self.segments)


def make_segments(
    poses: np.ndarray, stroke_index: np.ndarray, lambda_points: int, overlap: int
) -> SegmentSet:
    """Cut each stroke of ``poses`` ``(N, D)`` (strokes contiguous) into λ-segments."""
    _check(lambda_points, overlap)
    poses = np.asarray(poses)
    stroke_index = np.asarray(stroke_index)
    dim = poses.shape[-1]
    stride = lambda_points - overlap
    segs: list[np.ndarray] = []
    seg_stroke: list[int] = []
    dropped: list[int] = []
    if len(poses):
        bounds = np.flatnonzero(np.diff(stroke_index) != 0) + 1
        starts = np.concatenate([[0], bounds])
        ends = np.concatenate([bounds, [len(poses)]])
        for s, e in zip(starts, ends, strict=True):
            n = e - s
            k = segments_per_stroke(n, lambda_points, overlap)
            if k == 0:
                dropped.append(int(stroke_index[s]))
                continue
            offset = (n - k * lambda_points) // 2 if overlap == 0 else 0
            first = s + offset + np.arange(k) * stride
            idx = first[:, None] + np.arange(lambda_points)[None, :]
            segs.append(poses[idx])
            seg_stroke.extend([int(stroke_index[s])] * k)
    if dropped:
        log.warning(
            "%d stroke(s) shorter than lambda=%d give no segment: %s",
            len(dropped),
            lambda_points,
            dropped,
        )
    out = np.concatenate(segs) if segs else np.zeros((0, lambda_points, dim), poses.dtype)
    return SegmentSet(out, np.asarray(seg_stroke, dtype=np.int64), tuple(dropped))
