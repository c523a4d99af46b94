"""A painting *program*: the ordered strokes of one part, as flat poses plus stroke indices."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from paintnet.conventions import POSE_DIM


@dataclass(frozen=True, eq=False)
class Program:
    """Strokes of one part.

    ``poses`` is ``(N, 6)`` float64 (deposit point in mm, unit spray direction), strokes stored
    contiguously in execution order; ``stroke_index`` ``(N,)`` gives each pose's 0-based stroke
    index (non-decreasing, contiguous); ``stroke_ids`` ``(S,)`` keeps the ids the strokes had in
    their file, so they can be written back unchanged.
    """

    poses: np.ndarray
    stroke_index: np.ndarray
    stroke_ids: np.ndarray

    def __post_init__(self) -> None:
        p = np.asarray(self.poses, dtype=np.float64).reshape(-1, POSE_DIM)
        si = np.asarray(self.stroke_index, dtype=np.int64).reshape(-1)
        ids = np.asarray(self.stroke_ids, dtype=np.int64).reshape(-1)
        if len(si) != len(p):
            raise ValueError(f"{len(p)} poses but {len(si)} stroke indices")
        if len(p):
            if si[0] != 0 or np.any(np.diff(si) < 0) or np.any(np.diff(si) > 1):
                raise ValueError("stroke_index must be 0-based, contiguous and non-decreasing")
            if si[-1] + 1 != len(ids):
                raise ValueError(f"{si[-1] + 1} strokes but {len(ids)} stroke ids")
        elif len(ids):
            raise ValueError("an empty program has no stroke ids")
        object.__setattr__(self, "poses", p)
        object.__setattr__(self, "stroke_index", si)
        object.__setattr__(self, "stroke_ids", ids)

    @classmethod
    def from_strokes(
        cls, strokes: Sequence[np.ndarray], stroke_ids: Sequence[int] | None = None
    ) -> Program:
        """Build from a list of ``(n_i, 6)`` arrays; empty strokes are skipped."""
        kept = [np.asarray(s, dtype=np.float64).reshape(-1, POSE_DIM) for s in strokes]
        ids_in = list(range(len(kept))) if stroke_ids is None else list(stroke_ids)
        if len(ids_in) != len(kept):
            raise ValueError("one stroke id per stroke is needed")
        pairs = [(s, i) for s, i in zip(kept, ids_in, strict=True) if len(s)]
        if not pairs:
            return cls.empty()
        poses = np.concatenate([s for s, _ in pairs])
        index = np.concatenate([np.full(len(s), k) for k, (s, _) in enumerate(pairs)])
        return cls(poses, index, np.array([i for _, i in pairs]))

    @classmethod
    def empty(cls) -> Program:
        return cls(np.zeros((0, POSE_DIM)), np.zeros(0, np.int64), np.zeros(0, np.int64))

    @property
    def num_poses(self) -> int:
        return len(self.poses)

    @property
    def num_strokes(self) -> int:
        return len(self.stroke_ids)

    @property
    def stroke_lengths(self) -> np.ndarray:
        """Poses per stroke, ``(S,)``."""
        return np.bincount(self.stroke_index, minlength=self.num_strokes)

    @property
    def stroke_starts(self) -> np.ndarray:
        """Index of each stroke's first pose, ``(S,)``."""
        return np.concatenate([[0], np.cumsum(self.stroke_lengths)[:-1]]).astype(np.int64)

    def strokes(self) -> list[np.ndarray]:
        """The strokes as a list of ``(n_i, 6)`` views."""
        bounds = np.cumsum(self.stroke_lengths)[:-1]
        return list(np.split(self.poses, bounds)) if self.num_poses else []

    def stroke_path_lengths_mm(self) -> np.ndarray:
        """Polyline length of each stroke's deposit points, ``(S,)`` mm."""
        out = np.zeros(self.num_strokes)
        for k, s in enumerate(self.strokes()):
            out[k] = np.linalg.norm(np.diff(s[:, :3], axis=0), axis=1).sum()
        return out

    def with_poses(self, poses: np.ndarray) -> Program:
        """Same strokes, new pose values (e.g. after smoothing)."""
        return Program(poses, self.stroke_index, self.stroke_ids)
