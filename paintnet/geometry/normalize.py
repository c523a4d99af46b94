"""The reversible transform between millimetres and the model's normalised 6-D space.

``model = [(xyz − center_mm) / scale_mm, weight_orient · d]``. It is a small frozen dataclass
that serialises to plain JSON and travels with every sample, run and prediction.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from paintnet.conventions import WEIGHT_ORIENT

NORMALIZATION_MODES = ("per-dataset", "per-mesh", "none")


@dataclass(frozen=True)
class Normalization:
    """Centre, scale and orientation weight of the normalised space."""

    center_mm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Mesh-vertex mean subtracted from positions (mm)."""
    scale_mm: float = 1.0
    """Positions are divided by this (mm per normalised unit)."""
    weight_orient: float = WEIGHT_ORIENT
    """Directions are multiplied by this."""

    def __post_init__(self) -> None:
        if not (np.isfinite(self.scale_mm) and self.scale_mm > 0):
            raise ValueError(f"scale_mm must be a positive finite number, got {self.scale_mm}")
        if not (np.isfinite(self.weight_orient) and self.weight_orient > 0):
            raise ValueError(f"weight_orient must be positive, got {self.weight_orient}")

    @classmethod
    def identity(cls) -> Normalization:
        """No centring, no scaling, unit orientation weight."""
        return cls((0.0, 0.0, 0.0), 1.0, 1.0)

    @property
    def center(self) -> np.ndarray:
        return np.asarray(self.center_mm, dtype=float)

    def points_to_model(self, xyz_mm: np.ndarray) -> np.ndarray:
        """Positions ``(..., 3)`` in mm -> normalised units."""
        return (np.asarray(xyz_mm, dtype=float) - self.center) / self.scale_mm

    def points_from_model(self, xyz: np.ndarray) -> np.ndarray:
        """Normalised positions ``(..., 3)`` -> mm."""
        return np.asarray(xyz, dtype=float) * self.scale_mm + self.center

    def poses_to_model(self, poses_mm: np.ndarray) -> np.ndarray:
        """Poses ``(..., 6)`` (mm, unit direction) -> normalised 6-D vectors."""
        p = np.asarray(poses_mm, dtype=float)
        return np.concatenate(
            [self.points_to_model(p[..., :3]), self.weight_orient * p[..., 3:6]], axis=-1
        )

    def poses_from_model(self, poses: np.ndarray, renormalize: bool = True) -> np.ndarray:
        """Normalised 6-D vectors -> poses in mm with (re-normalised) unit directions."""
        p = np.asarray(poses, dtype=float)
        d = p[..., 3:6] / self.weight_orient
        if renormalize:
            n = np.linalg.norm(d, axis=-1, keepdims=True)
            d = d / np.where(n > 1e-12, n, 1.0)
        return np.concatenate([self.points_from_model(p[..., :3]), d], axis=-1)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["center_mm"] = [float(v) for v in self.center_mm]
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Normalization:
        return cls(
            center_mm=tuple(float(v) for v in d["center_mm"]),  # type: ignore[arg-type]
            scale_mm=float(d["scale_mm"]),
            weight_orient=float(d.get("weight_orient", WEIGHT_ORIENT)),
        )


def max_vertex_distance_mm(vertices_mm: np.ndarray) -> float:
    """Max distance of a vertex from the vertex mean: the per-mesh scale ([PaintNet-code])."""
    v = np.asarray(vertices_mm, dtype=float)
    return float(np.linalg.norm(v - v.mean(axis=0), axis=1).max())


def per_dataset_scale_mm(train_vertex_sets: list[np.ndarray]) -> float:
    """Mean over the *train* meshes of their max vertex distance (the per-dataset factor)."""
    if not train_vertex_sets:
        raise ValueError("per-dataset scale needs at least one training mesh")
    return float(np.mean([max_vertex_distance_mm(v) for v in train_vertex_sets]))


def make_normalization(
    vertices_mm: np.ndarray,
    mode: str,
    dataset_scale_mm: float | None = None,
    weight_orient: float = WEIGHT_ORIENT,
) -> Normalization:
    """The transform of one part: centre on its vertex mean, scale by ``mode``.

    ``per-dataset`` needs ``dataset_scale_mm`` (computed on the train split only);
    ``per-mesh`` uses this mesh's own max vertex distance; ``none`` keeps millimetres.
    """
    v = np.asarray(vertices_mm, dtype=float)
    center = tuple(float(x) for x in v.mean(axis=0))
    if mode == "per-dataset":
        if dataset_scale_mm is None:
            raise ValueError("per-dataset normalisation needs dataset_scale_mm")
        scale = float(dataset_scale_mm)
    elif mode == "per-mesh":
        scale = max_vertex_distance_mm(v)
    elif mode == "none":
        scale = 1.0
    else:
        raise ValueError(f"unknown normalisation {mode!r}; expected one of {NORMALIZATION_MODES}")
    return Normalization(center, scale, weight_orient)  # type: ignore[arg-type]
