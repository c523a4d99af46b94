"""Value types of a reach check: its configuration, robot base poses, the part positioner, the
stations of a cell and the pose statuses. The lowest layer of :mod:`paintnet.robot` above the
model: the solver, the placement search and the report all speak these.

Frames: the *part frame* is the program's; the *cell frame* is the part frame with the
positioner at 0°. A :class:`Hanger` (a rotary hanger: the part hangs from a spindle that turns
it about a vertical axis, so every side and the bottom face the robot in turn) at angle θ puts
part point ``p`` at cell point ``a + Rz(θ)(p − a)`` (``a`` the axis). A :class:`Station` is one
robot base in the cell frame at one positioner angle; the solver works with its base expressed
in the part frame (:meth:`Hanger.station_base`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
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
    gun_angle_deg: float = 0.0
    roll_candidates: int = 24
    position_tol_mm: float = 0.05
    axis_tol_deg: float = 0.05
    flip_deg: float = 30.0
    singular_margin: float = 0.01
    collision_spacing_mm: float = 15.0
    stroke_tries: int = 3
    placement_poses: int = 150
    assign_poses: int = 1000
    corner_deg: float = 50.0
    positioner_speed_deg_s: float = 60.0
    switch_s: float = 1.5
    """What cutting a stroke between two stations costs beyond the hanger's move, in seconds
    (the air move out and back in), as the run assignment prices it
    (:func:`paintnet.robot.placement.assign_runs`; the plan prices a state switch the same)."""

    @property
    def gun_axial_mm(self) -> float:
        """How far the flange sits behind the nozzle along the spray axis (all of the body for
        a straight gun; with an angled head the flange lies on a circle about that point)."""
        return self.gun_length_mm * math.cos(math.radians(self.gun_angle_deg))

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


POSITIONERS: tuple[str, ...] = ("none", "hanger")
"""``none``: the part is fixed (every station another robot); ``hanger``: one robot, the part
on a rotary hanger (every station another hanger angle)."""


def _rz(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class Hanger:
    """A rotary hanger on a hoist: turns the part about the vertical axis through
    ``(axis_x_mm, axis_y_mm)`` (part frame) at up to ``speed_deg_s`` and raises it by
    ``lift_mm`` at ``lift_speed_mm_s``; the part hangs free, so its bottom is sprayed from
    below (a gun pointing up needs its nozzle well above the robot's base: the hoist lifts
    the part for the bottom face)."""

    axis_x_mm: float = 0.0
    axis_y_mm: float = 0.0
    speed_deg_s: float = 60.0
    lift_speed_mm_s: float = 250.0

    def axis(self) -> np.ndarray:
        return np.array([self.axis_x_mm, self.axis_y_mm, 0.0])

    def part_to_cell(
        self, points: np.ndarray, angle_deg: float, lift_mm: float = 0.0
    ) -> np.ndarray:
        """Part-frame points ``(N, 3)`` where the hanger at ``angle_deg`` (raised by
        ``lift_mm``) puts them (cell frame)."""
        a = self.axis()
        return (np.asarray(points, float) - a) @ _rz(angle_deg).T + a + [0.0, 0.0, lift_mm]

    def cell_to_part(
        self, points: np.ndarray, angle_deg: float, lift_mm: float = 0.0
    ) -> np.ndarray:
        a = self.axis()
        return (np.asarray(points, float) - a - [0.0, 0.0, lift_mm]) @ _rz(angle_deg) + a

    def station_base(
        self, robot_base: BasePose, angle_deg: float, lift_mm: float = 0.0
    ) -> BasePose:
        """The robot base (cell frame) seen from the part turned by ``angle_deg`` and raised by
        ``lift_mm``: the base the solver uses (part frame)."""
        t = self.cell_to_part(robot_base.translation()[None] - [0.0, 0.0, lift_mm], angle_deg)[0]
        yaw = (robot_base.yaw_deg - angle_deg + 180.0) % 360.0 - 180.0
        return BasePose(float(t[0]), float(t[1]), float(t[2]), float(yaw))


@dataclass(frozen=True)
class Station:
    """One way the cell runs poses: robot ``robot`` at ``robot_base`` (cell frame) with the
    positioner at ``positioner_deg`` and ``lift_mm`` (None: no positioner, the cell frame is
    the part frame); ``base`` is that robot base in the part frame."""

    base: BasePose
    robot: int = 0
    robot_base: BasePose | None = None
    positioner_deg: float | None = None
    lift_mm: float | None = None

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = asdict(self.base)
        d["robot"] = self.robot
        d["robot_base"] = asdict(self.robot_base or self.base)
        d["positioner_deg"] = self.positioner_deg
        d["lift_mm"] = self.lift_mm
        return d
