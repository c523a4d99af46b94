"""Value types of a reach check: its configuration, a robot base pose in the part frame and
the pose statuses. The lowest layer of :mod:`paintnet.robot` above the model: the solver,
the placement search and the report all speak these."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from paintnet.config_keys import config_from_dict, config_to_dict
from paintnet.conventions import STANDOFF_MM
from paintnet.errors import InputError

STATUSES: tuple[str, ...] = (
    "ok", "unreachable", "joint_limit", "collision", "wrist_flip", "speed_limit", "singular",
)  # fmt: skip


@dataclass(frozen=True)
class ReachConfig:
    """Tolerances and gun geometry of a reach check (saved in ``reach.json``)."""

    standoff_mm: float = STANDOFF_MM
    gun_length_mm: float = 300.0
    gun_radius_mm: float = 40.0
    position_tol_mm: float = 0.05
    axis_tol_deg: float = 0.05
    flip_deg: float = 30.0
    singular_margin: float = 0.01
    collision_spacing_mm: float = 15.0
    stroke_tries: int = 3
    placement_poses: int = 150

    def to_dict(self) -> dict[str, Any]:
        return config_to_dict(self)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> ReachConfig:
        return config_from_dict(cls, d, "reach config")


@dataclass(frozen=True)
class BasePose:
    """Robot base in the part frame: position (mm) and yaw about +z (degrees, file boundary)."""

    x_mm: float = 0.0
    y_mm: float = 0.0
    z_mm: float = 0.0
    yaw_deg: float = 0.0

    @classmethod
    def parse(cls, text: str) -> BasePose:
        """``"x,y,z,yaw_deg"`` (mm, degrees)."""
        try:
            vals = [float(v) for v in text.split(",")]
        except ValueError as e:
            raise InputError(f"--base must be 'auto' or x,y,z,yaw_deg, got {text!r}") from e
        if len(vals) != 4 or not all(math.isfinite(v) for v in vals):
            raise InputError(f"--base must be 'auto' or x,y,z,yaw_deg, got {text!r}")
        return cls(*vals)

    def rotation(self) -> np.ndarray:
        c, s = math.cos(math.radians(self.yaw_deg)), math.sin(math.radians(self.yaw_deg))
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def translation(self) -> np.ndarray:
        return np.array([self.x_mm, self.y_mm, self.z_mm])

    def to_base(self, points: np.ndarray) -> np.ndarray:
        """Part-frame points/vectors ``(N, 3)`` into the base frame (vectors: pass ``vector``)."""
        return (np.asarray(points, float) - self.translation()) @ self.rotation()

    def to_part(self, points: np.ndarray) -> np.ndarray:
        return np.asarray(points, float) @ self.rotation().T + self.translation()
