"""Pose maths shared by the robot-program writers: TCP, tool frames, KUKA angles, stroke stats.

Robot programs describe the *nozzle* (the TCP), not the deposit point: the TCP sits
``standoff_mm`` behind the deposit point, at ``p − standoff_mm · d``. Its orientation is a tool
frame with one axis along the spray direction ``d``; the roll about ``d`` is free (a conic gun is
symmetric about its axis) and is parallel-transported along each stroke
(:func:`paintnet.geometry.frames.transported_frames`: the first pose of a stroke takes the minimal
rotation from ``e_x``, each next frame turns exactly as much as the spray direction does, so no
roll flip inside a paint pass):

* ``tool_axis="x"``: the tool x axis is ``d`` (PaintNet's own frame, and KUKA's convention that
  the tool's working direction is +X);
* ``tool_axis="z"``: the tool z axis is ``d`` (ABB's convention: tool z points out of the tool),
  obtained as ``R_x · Ry(+90°)``, since ``Ry(90°) e_z = e_x``.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from paintnet.geometry.frames import transported_frames
from paintnet.geometry.poses import direction_to_rotation
from paintnet.program import Program

TOOL_AXES = ("x", "z")
_X_TO_Z = Rotation.from_euler("y", 90.0, degrees=True)


def tcp_positions_mm(poses: np.ndarray, standoff_mm: float) -> np.ndarray:
    """Nozzle positions ``(N, 3)``: deposit points moved back by the standoff along ``−d``."""
    p = np.asarray(poses, dtype=float)
    return p[:, :3] - standoff_mm * p[:, 3:6]


def tool_rotation(
    directions: np.ndarray, tool_axis: str = "x", stroke_index: np.ndarray | None = None
) -> Rotation:
    """Tool frames whose ``tool_axis`` axis is each unit direction.

    Roll: transported along the strokes given by ``stroke_index`` (``(N,)``), or the minimal
    rotation from ``e_x`` for each direction alone when it is None.
    """
    if stroke_index is None:
        r = direction_to_rotation(directions)
    else:
        r = transported_frames(directions, stroke_index)
    if tool_axis == "x":
        return r
    if tool_axis == "z":
        return r * _X_TO_Z
    raise ValueError(f"tool_axis must be one of {TOOL_AXES}, got {tool_axis!r}")


def program_tool_rotation(program: Program, tool_axis: str = "x") -> Rotation:
    """The tool frame of every pose of ``program`` (``(N,)``), roll transported along strokes."""
    return tool_rotation(program.poses[:, 3:6], tool_axis, program.stroke_index)


def quaternions_wxyz(rotation: Rotation) -> np.ndarray:
    """Unit quaternions ``(N, 4)`` scalar first, sign fixed so that ``w ≥ 0``."""
    xyzw = np.atleast_2d(rotation.as_quat())
    q = np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=1)
    q[q[:, 0] < 0] *= -1.0
    return q


def kuka_abc_deg(rotation: Rotation) -> np.ndarray:
    """KUKA angles ``(N, 3)`` = (A, B, C) in degrees with ``R = Rz(A) · Ry(B) · Rx(C)``.

    A turns about Z, then B about the new Y, then C about the newest X (intrinsic Z-Y'-X'').
    At gimbal lock (B = ±90°, e.g. a gun pointing straight down with tool X along the spray)
    A and C are not unique; C is set to 0 and A carries the whole turn.
    """
    m = np.atleast_3d(rotation.as_matrix()).reshape(-1, 3, 3)
    cos_b = np.hypot(m[:, 0, 0], m[:, 1, 0])
    b = np.arctan2(-m[:, 2, 0], cos_b)
    a = np.arctan2(m[:, 1, 0], m[:, 0, 0])
    c = np.arctan2(m[:, 2, 1], m[:, 2, 2])
    lock = cos_b < 1e-9
    # With cos B = 0: R = [[0, ∓sin(A∓C)..]]; taking C = 0 gives A = atan2(−m01, m11).
    a[lock] = np.arctan2(-m[lock, 0, 1], m[lock, 1, 1])
    c[lock] = 0.0
    return np.rad2deg(np.stack([a, b, c], axis=1))


def stroke_stats(program: Program, gun_speed_mm_s: float) -> list[dict[str, float | int]]:
    """Per stroke: id, pose count, deposit-path length (mm) and duration (s) at the gun speed."""
    if gun_speed_mm_s <= 0:
        raise ValueError(f"gun_speed_mm_s must be positive, got {gun_speed_mm_s}")
    lengths = program.stroke_path_lengths_mm()
    return [
        {
            "stroke_id": int(i),
            "num_poses": int(n),
            "length_mm": float(length),
            "duration_s": float(length / gun_speed_mm_s),
        }
        for i, n, length in zip(program.stroke_ids, program.stroke_lengths, lengths)
    ]


def fmt(value: float, decimals: int) -> str:
    """Fixed-point text with no ``-0`` (deterministic programs, diff-friendly)."""
    v = round(float(value), decimals) + 0.0
    return f"{v:.{decimals}f}"


def identifier(name: str, max_len: int) -> str:
    """A robot-language identifier from a file stem: letters, digits, ``_``; starts with a letter."""
    out = "".join(ch if ch.isalnum() and ch.isascii() else "_" for ch in name)
    if not out or not out[0].isalpha():
        out = "P" + out
    return out[:max_len]
