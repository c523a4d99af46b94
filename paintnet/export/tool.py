"""The spray gun as the controller's tool: where the TCP sits on the flange.

Exported targets are poses of a tool frame at the nozzle with one axis along the spray (tool z
for RAPID, tool X for KRL; :mod:`paintnet.export.robot`). The controller moves that frame only
if its tool definition puts it at the gun's nozzle. For a gun whose body runs ``length_mm``
along flange z and whose head sprays at ``head_angle_deg`` from it (0: a straight gun), the
TCP is ``(0, 0, length_mm)`` in the flange frame, turned by ``Ry(head_angle)``: tool z is the
spray axis and tool x the side the body leaves the nozzle on (KRL's frame, tool X along the
spray, is that turned by ``Ry(−90°)``). The robot model builds its TCP from the same transform
(:class:`paintnet.robot.model.Gun`), so the reach check and the written tool agree.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from paintnet.export.robot import _X_TO_Z, fmt, kuka_abc_deg, quaternions_wxyz

GUN_MASS_KG = 2.0
"""Load data written with a RAPID tooldata (a placeholder: set the real gun's)."""


def tool_in_flange(
    length_mm: float, head_angle_deg: float = 0.0, tool_axis: str = "z"
) -> tuple[np.ndarray, Rotation]:
    """TCP position (mm) and rotation in the flange frame; ``tool_axis``: the tool axis along
    the spray (``"z"``: ABB, ``"x"``: KUKA)."""
    if not (np.isfinite(head_angle_deg) and 0.0 <= head_angle_deg <= 120.0):
        raise ValueError(f"the gun head angle must be 0-120 deg, got {head_angle_deg}")
    rot = Rotation.from_euler("y", head_angle_deg, degrees=True)
    if tool_axis == "x":
        rot = rot * _X_TO_Z.inv()
    elif tool_axis != "z":
        raise ValueError(f"tool_axis must be 'x' or 'z', got {tool_axis!r}")
    return np.array([0.0, 0.0, float(length_mm)]), rot


def rapid_tooldata(
    name: str, length_mm: float, head_angle_deg: float = 0.0, tool_axis: str = "z"
) -> str:
    """``PERS tooldata`` for the gun (robot-held; load data a placeholder: mass
    :data:`GUN_MASS_KG`, centre of gravity half-way along the body)."""
    xyz, rot = tool_in_flange(length_mm, head_angle_deg, tool_axis)
    pos = ",".join(fmt(v, 3) for v in xyz)
    quat = ",".join(fmt(v, 6) for v in quaternions_wxyz(rot)[0])
    cog = f"[0,0,{fmt(0.5 * length_mm, 3)}]"
    return (
        f"PERS tooldata {name} := [TRUE,[[{pos}],[{quat}]],"
        f"[{fmt(GUN_MASS_KG, 2)},{cog},[1,0,0,0],0,0,0]];"
    )


def krl_tool_frame(length_mm: float, head_angle_deg: float = 0.0) -> str:
    """The gun's tool frame as a KRL ``FRAME`` aggregate (tool X along the spray)."""
    xyz, rot = tool_in_flange(length_mm, head_angle_deg, "x")
    vals = [*(fmt(v, 3) for v in xyz), *(fmt(v, 4) for v in kuka_abc_deg(rot)[0])]
    return "{" + ", ".join(f"{k} {v}" for k, v in zip("XYZABC", vals)) + "}"
