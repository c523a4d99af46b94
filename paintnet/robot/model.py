"""Robot arms as Pinocchio models: a built-in DH table, the user's DH table file or a URDF.

Kinematics come from Pinocchio (the optional ``robot`` extra), never from hand-written maths:
a DH table is turned into a Pinocchio joint tree (standard DH ``Rz(θ + offset) · Tz(d) · Tx(a) ·
Rx(α)`` per joint: a revolute joint about z followed by a fixed placement), a URDF is loaded by
Pinocchio's parser. Pinocchio works in metres; this module speaks millimetres.

DH table file (JSON; ``paintnet/robot/data/*.json`` are examples)::

    {"name": "my-robot",
     "convention": "standard",            # only standard DH
     "joints": [                          # base to flange, one entry per revolute joint
        {"a_mm": 320, "d_mm": 780, "alpha_deg": -90, "offset_deg": 0,
         "min_deg": -170, "max_deg": 170, "max_speed_deg_s": 100,
         "radius_mm": 250},               # collision radius of the link after this joint
        ...]}

The flange is the last DH frame; its z axis points out of the flange. The spray gun is mounted
on it (see :class:`Gun`): its body runs ``length_mm`` along flange z to the nozzle (the TCP);
a straight gun sprays along flange z, an angled head sprays at ``head_angle_deg`` from it (tool
frame ``flange · Tz(length) · Ry(angle)``: tool z is the spray axis, tool x the side the body
leaves the nozzle on). An optional linear track (``track_mm``) adds a prismatic first joint
moving the base along its own y axis over ``[0, track_mm]``.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from paintnet.errors import InputError
from paintnet.export.tool import tool_in_flange

DEFAULT_ROBOT = "irb6640"
ROBOT_EXTRA_HINT = "the robot model needs Pinocchio: pip install 'paintnet[robot]'"
_DH_KEYS = {
    "a_mm", "d_mm", "alpha_deg", "offset_deg", "min_deg", "max_deg", "max_speed_deg_s",
    "radius_mm",
}  # fmt: skip
DEFAULT_LINK_RADIUS_MM = 80.0
TRACK_SPEED_MM_S = 1500.0


class RobotUnavailable(InputError):
    """Pinocchio (the ``robot`` extra) is not installed."""


def builtin_robots() -> list[str]:
    """Names of the DH tables shipped in ``paintnet/robot/data``."""
    root = resources.files("paintnet.robot") / "data"
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".json"))


def builtin_table(name: str = DEFAULT_ROBOT) -> dict[str, Any]:
    """The DH table of a built-in robot (the JSON's dict form)."""
    if name not in builtin_robots():
        raise InputError(f"unknown built-in robot {name!r}: one of {', '.join(builtin_robots())}")
    text = (resources.files("paintnet.robot") / "data" / f"{name}.json").read_text("utf-8")
    return dict(json.loads(text))


def dh_last_link(table: dict[str, Any]) -> tuple[np.ndarray, float]:
    """The last link of a DH table without Pinocchio: the last joint's origin (the wrist end of
    the link the gun is mounted on) in the flange frame (mm), and the link's collision radius.

    The same placement :func:`robot_from_dh` gives Pinocchio, inverted as
    :class:`RobotModel` does; the synthetic experts (:mod:`paintnet.robot.tool`) keep the
    straight gun and this link clear of the part without the ``robot`` extra.
    """
    j = table["joints"][-1]
    off, alpha = math.radians(float(j.get("offset_deg", 0.0))), math.radians(float(j["alpha_deg"]))
    co, so, ca, sa = math.cos(off), math.sin(off), math.cos(alpha), math.sin(alpha)
    rz = np.array([[co, -so, 0.0], [so, co, 0.0], [0.0, 0.0, 1.0]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, ca, -sa], [0.0, sa, ca]])
    t = rz @ np.array([float(j["a_mm"]), 0.0, float(j["d_mm"])])
    radius = float(j.get("radius_mm", DEFAULT_LINK_RADIUS_MM))
    return -(rz @ rx).T @ t, radius


def dh_forearm(table: dict[str, Any]) -> tuple[float, float]:
    """Length and collision radius (mm) of the link that ends at the wrist: the last link
    before the flange's one with a length (a spherical wrist's zero-length link skipped)."""
    for j in table["joints"][-2::-1]:
        length = math.hypot(float(j["a_mm"]), float(j["d_mm"]))
        if length > 1e-6:
            return length, float(j.get("radius_mm", DEFAULT_LINK_RADIUS_MM))
    return 0.0, 0.0


def _pin():
    try:
        import pinocchio as pin
    except ImportError as e:  # pragma: no cover - depends on the installed extras
        raise RobotUnavailable(ROBOT_EXTRA_HINT) from e
    return pin


@dataclass(frozen=True)
class Gun:
    """The spray gun as a tool: a cylinder from the flange to the nozzle (the TCP).

    ``head_angle_deg`` is the angle between the body (flange z) and the spray axis: 0 for a
    straight gun (the roll about the spray axis moves only the wrist), 45 or 90 for the angled
    heads of paint cells, where the roll chooses on which side of the spray axis the body and
    the wrist go (:mod:`paintnet.robot.roll` spends it on clearance).
    """

    length_mm: float = 300.0
    radius_mm: float = 40.0
    head_angle_deg: float = 0.0

    def tcp_in_flange(self) -> tuple[np.ndarray, np.ndarray]:
        """The tool frame in the flange frame: position (mm) and rotation ``Ry(angle)``; its z
        axis is the spray axis, its x axis points from the body's line towards the side the
        body leaves the nozzle on. The exported tool definitions use the same transform
        (:func:`paintnet.export.tool.tool_in_flange`)."""
        xyz, rot = tool_in_flange(self.length_mm, self.head_angle_deg, "z")
        return xyz, rot.as_matrix()


class RobotModel:
    """A serial arm (+ optional track) with a gun TCP; joint vectors in rad (track: mm).

    ``lower``/``upper`` are the joint limits and ``max_speed`` the joint speed limits (rad/s;
    mm/s for the track); ``link_radius_mm`` the collision radius of the segment between joint
    origin ``i`` and the next origin (the last one: the flange to the wrist).
    """

    def __init__(
        self,
        name: str,
        model: Any,
        link_radius_mm: np.ndarray,
        gun: Gun,
        track_mm: float | None,
        flange: Any = None,
    ) -> None:
        """``flange``: placement (Pinocchio SE3) of the flange in the last joint's frame."""
        pin = _pin()
        self.name = name
        self.source: str | None = None
        """What :func:`load_robot` built it from: the built-in name or the file's absolute path
        (None: built otherwise). ``reach.json`` records it to rebuild the arm."""
        self.gun = gun
        self.track_mm = track_mm
        self.model = model
        self.data = model.createData()
        self.nq = int(model.nq)
        self.joint_names = tuple(str(n) for n in model.names[1:])
        last_joint = model.njoints - 1
        flange = pin.SE3.Identity() if flange is None else flange
        if not (math.isfinite(gun.head_angle_deg) and 0.0 <= gun.head_angle_deg <= 120.0):
            raise InputError(f"the gun head angle must be 0-120 deg, got {gun.head_angle_deg}")
        tcp_t, tcp_r = gun.tcp_in_flange()
        gun_offset = pin.SE3(tcp_r, tcp_t / 1000.0)
        op = pin.FrameType.OP_FRAME
        self.flange_frame = model.addFrame(pin.Frame("paintnet_flange", last_joint, flange, op))
        self.tcp_frame = model.addFrame(
            pin.Frame("paintnet_tcp", last_joint, flange * gun_offset, op)
        )
        self.data = model.createData()
        # The last joint's origin (the wrist end of the last link) in the flange frame: rigid.
        self.wrist_in_flange_mm = -np.asarray(flange.rotation).T @ (
            np.asarray(flange.translation) * 1000.0
        )
        self.link_radius_mm = np.asarray(link_radius_mm, dtype=float)
        scale = np.ones(self.nq)
        if track_mm is not None:
            scale[0] = 1000.0  # the track's joint value is metres inside Pinocchio
        self._scale = scale
        self.lower = np.asarray(model.lowerPositionLimit, dtype=float) * scale
        self.upper = np.asarray(model.upperPositionLimit, dtype=float) * scale
        self.max_speed = np.asarray(model.velocityLimit, dtype=float) * scale
        self._pin_mod = pin

    # --- kinematics (q in rad / mm) -------------------------------------------------------
    def _q(self, q: np.ndarray) -> np.ndarray:
        return np.asarray(q, dtype=float) / self._scale

    def tcp(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nozzle position (mm, robot base frame) and spray axis (tool z) at joints ``q``."""
        pin = self._pin_mod
        pin.framesForwardKinematics(self.model, self.data, self._q(q))
        m = self.data.oMf[self.tcp_frame]
        return np.array(m.translation) * 1000.0, np.array(m.rotation[:, 2])

    def tool_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nozzle position (mm) and the tool frame's rotation (columns x, y, z = spray axis)."""
        pin = self._pin_mod
        pin.framesForwardKinematics(self.model, self.data, self._q(q))
        m = self.data.oMf[self.tcp_frame]
        return np.array(m.translation) * 1000.0, np.array(m.rotation)

    def tcp_and_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Nozzle (mm), axis, and the 6×nq world-aligned Jacobian ([v in mm/unit; ω])."""
        p, r, jac = self.tcp_pose_and_jacobian(q)
        return p, r[:, 2], jac

    def tcp_pose_and_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Nozzle (mm), the tool rotation (columns x, y, z = spray axis) and the Jacobian."""
        pin = self._pin_mod
        qq = self._q(q)
        j = pin.computeFrameJacobian(
            self.model, self.data, qq, self.tcp_frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        pin.updateFramePlacement(self.model, self.data, self.tcp_frame)
        m = self.data.oMf[self.tcp_frame]
        jac = np.array(j)
        jac[:3] *= 1000.0
        jac /= self._scale[None, :]
        return np.array(m.translation) * 1000.0, np.array(m.rotation), jac

    def origins_mm(self, q: np.ndarray) -> np.ndarray:
        """Joint origins, the flange and the nozzle ``(nq + 2, 3)`` in mm (base frame)."""
        pin = self._pin_mod
        pin.framesForwardKinematics(self.model, self.data, self._q(q))
        pts = [np.array(self.data.oMi[i].translation) for i in range(1, self.model.njoints)]
        pts.append(np.array(self.data.oMf[self.flange_frame].translation))
        pts.append(np.array(self.data.oMf[self.tcp_frame].translation))
        return np.array(pts) * 1000.0

    def reach_mm(self) -> float:
        """Largest distance of the nozzle from the first arm joint (sampled configurations;
        computed once)."""
        cached = getattr(self, "_reach", None)
        if cached is not None:
            return float(cached)
        rng = np.random.default_rng(0)
        arm = slice(1 if self.track_mm is not None else 0, self.nq)
        best = 0.0
        for _ in range(400):
            q = np.zeros(self.nq)
            q[arm] = rng.uniform(self.lower[arm], self.upper[arm])
            o = self.origins_mm(q)
            best = max(best, float(np.linalg.norm(o[-1] - o[1 if self.track_mm else 0])))
        self._reach: float | None = best
        return best


# --- building models ---------------------------------------------------------------------


def _se3_dh(pin, a_m: float, d_m: float, alpha: float, offset: float):
    """Fixed part of one standard DH link: ``Rz(offset) · Tz(d) · Tx(a) · Rx(α)``."""
    co, so, ca, sa = math.cos(offset), math.sin(offset), math.cos(alpha), math.sin(alpha)
    rz = np.array([[co, -so, 0.0], [so, co, 0.0], [0.0, 0.0, 1.0]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, ca, -sa], [0.0, sa, ca]])
    t = rz @ np.array([a_m, 0.0, d_m])
    return pin.SE3(rz @ rx, t)


def _add_track(pin, model, track_mm: float) -> int:
    return model.addJoint(
        0,
        pin.JointModelPY(),
        pin.SE3.Identity(),
        "track",
        np.array([1e3]),
        np.array([TRACK_SPEED_MM_S / 1000.0]),
        np.array([0.0]),
        np.array([track_mm / 1000.0]),
    )


def robot_from_dh(
    table: dict[str, Any], gun: Gun = Gun(), track_mm: float | None = None, source: str = "DH"
) -> RobotModel:
    """A model from a DH table (the dict form of the DH file; see the module docstring)."""
    pin = _pin()
    joints = table.get("joints")
    if table.get("convention", "standard") != "standard":
        raise InputError("only standard DH tables are supported (convention: standard)", source)
    if not isinstance(joints, list) or not 1 <= len(joints) <= 12:
        raise InputError("a DH table needs a 'joints' list of 1 to 12 entries", source)
    model = pin.Model()
    parent = _add_track(pin, model, track_mm) if track_mm is not None else 0
    placement = pin.SE3.Identity()
    radii = [DEFAULT_LINK_RADIUS_MM] if track_mm is not None else []
    for k, j in enumerate(joints):
        if not isinstance(j, dict):
            raise InputError(f"DH joint {k + 1} is not an object", source)
        unknown = set(j) - _DH_KEYS
        missing = {"a_mm", "d_mm", "alpha_deg"} - set(j)
        if unknown or missing:
            raise InputError(
                f"DH joint {k + 1}: unknown keys {sorted(unknown)} / missing {sorted(missing)}",
                source,
            )
        try:
            vals = {key: float(v) for key, v in j.items()}
        except (TypeError, ValueError) as e:
            raise InputError(f"DH joint {k + 1}: values must be numbers", source) from e
        lo = math.radians(vals.get("min_deg", -180.0))
        hi = math.radians(vals.get("max_deg", 180.0))
        if not lo < hi or not all(math.isfinite(v) for v in vals.values()):
            raise InputError(f"DH joint {k + 1}: needs finite values and min_deg < max_deg", source)
        speed = math.radians(vals.get("max_speed_deg_s", 180.0))
        parent = model.addJoint(
            parent,
            pin.JointModelRZ(),
            placement,
            f"joint{k + 1}",
            np.array([1e3]),
            np.array([speed]),
            np.array([lo]),
            np.array([hi]),
        )
        placement = _se3_dh(
            pin,
            vals["a_mm"] / 1000.0,
            vals["d_mm"] / 1000.0,
            math.radians(vals["alpha_deg"]),
            math.radians(vals.get("offset_deg", 0.0)),
        )
        radii.append(vals.get("radius_mm", DEFAULT_LINK_RADIUS_MM))
    name = str(table.get("name", source))
    return RobotModel(name, model, np.array(radii), gun, track_mm, flange=placement)


def load_dh_file(path: str | Path, gun: Gun = Gun(), track_mm: float | None = None) -> RobotModel:
    path = Path(path)
    try:
        table = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise InputError(f"cannot read the DH table: {e}", path) from e
    if not isinstance(table, dict):
        raise InputError("a DH table file holds one JSON object", path)
    return robot_from_dh(table, gun, track_mm, str(path))


@contextlib.contextmanager
def _quiet_native_stderr() -> Iterator[None]:
    """File descriptor 2 sent to /dev/null while a C++ library runs (its own prints, not
    Python's), restored afterwards."""
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:  # no usable descriptor 2 (embedded interpreters): nothing to silence
        yield
        return
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 2)
            yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def load_urdf(path: str | Path, gun: Gun = Gun(), track_mm: float | None = None) -> RobotModel:
    """A model from a URDF (Pinocchio's parser); the flange is the last frame on the last joint.

    Only serial arms with bounded revolute/prismatic joints (``nq == nv``); missing velocity
    limits count as unlimited. ``track_mm`` is not supported with a URDF (model it in the URDF).
    """
    pin = _pin()
    path = Path(path)
    if track_mm is not None:
        raise InputError("--track-mm works with DH tables; put the track into the URDF", path)
    if not path.is_file():
        raise InputError("no such URDF file", path)
    try:
        with _quiet_native_stderr():  # urdfdom prints its parse errors itself; ours is one line
            model = pin.buildModelFromUrdf(str(path))
    except Exception as e:  # Pinocchio raises plain RuntimeError/ValueError on bad files
        first = " ".join(str(e).split())[:200] or type(e).__name__
        raise InputError(f"the URDF does not load: {first}", path) from e
    if model.nq != model.nv:
        raise InputError("continuous joints are not supported: give every joint limits", path)
    if model.nq < 5:
        raise InputError(f"the URDF has {model.nq} joints; a painting arm needs at least 5", path)
    last = model.njoints - 1
    flange = pin.SE3.Identity()
    for f in model.frames:
        if f.parentJoint == last:
            flange = f.placement
    vel = np.asarray(model.velocityLimit, dtype=float)
    model.velocityLimit = np.where(vel > 0, vel, 1e3)
    radii = np.full(model.nq, DEFAULT_LINK_RADIUS_MM)
    return RobotModel(path.stem, model, radii, gun, None, flange=flange)


def load_robot(
    spec: str | Path = DEFAULT_ROBOT, gun: Gun = Gun(), track_mm: float | None = None
) -> RobotModel:
    """A built-in robot by name, a DH table ``.json`` file or a ``.urdf`` file (its
    :attr:`RobotModel.source`: the name or the file's absolute path)."""
    if track_mm is not None and not (math.isfinite(track_mm) and track_mm > 0):
        raise InputError(f"--track-mm must be a positive length in mm, got {track_mm}")
    text = str(spec)
    if text in builtin_robots():
        model = robot_from_dh(builtin_table(text), gun, track_mm, text)
        model.source = text
        return model
    path = Path(text)
    suffix = path.suffix.lower()
    if suffix == ".urdf":
        model = load_urdf(path, gun, track_mm)
    elif suffix == ".json" and path.is_file():
        model = load_dh_file(path, gun, track_mm)
    else:
        raise InputError(
            f"unknown robot {text!r}: give one of {', '.join(builtin_robots())}, "
            "a DH table .json or a .urdf file"
        )
    model.source = str(path.resolve())
    return model
