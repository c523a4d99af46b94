"""Tool roll along strokes: consecutive frames turn no more than the spray direction does.

The minimal rotation from ``e_x`` flips the roll near ``d = −e_x`` (a wrist flip mid-pass); the
exporters transport the frame along each stroke instead (paintnet/geometry/frames.py).
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from paintnet.export.krl import format_krl
from paintnet.export.rapid import format_rapid
from paintnet.export.robot import program_tool_rotation, tool_rotation
from paintnet.export.table import format_csv
from paintnet.geometry.frames import minimal_rotations, transported_frames
from paintnet.geometry.poses import angle_between
from paintnet.program import Program
from paintnet.synth import generate_sample

TOL_RAD = np.deg2rad(0.01)


def _excess_turn(rot: Rotation, program: Program) -> np.ndarray:
    """Per consecutive in-stroke pair: frame turn angle minus spray-direction turn angle."""
    same = program.stroke_index[1:] == program.stroke_index[:-1]
    d = program.poses[:, 3:6]
    frame_turn = (rot[:-1].inv() * rot[1:]).magnitude()
    return (frame_turn - angle_between(d[:-1], d[1:]))[same]


def _crossing_stroke() -> Program:
    """A stroke whose spray direction sweeps just past −x, where the minimal rotation flips."""
    a = np.linspace(-0.2, 0.2, 41)
    d = np.stack([-np.ones_like(a), a, np.full_like(a, 0.003)], axis=1)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    p = np.stack([np.zeros_like(a), 10.0 * np.arange(len(a)), np.zeros_like(a)], axis=1)
    return Program.from_strokes([np.hstack([p, d])])


def _demo_like() -> list[Program]:
    out = []
    for cat, idx in (("cuboids", 0), ("windows", 1), ("containers", 0)):
        _, prog, _ = generate_sample(cat, 0, idx)
        out.append(Program.from_strokes([s[::8] for s in prog.strokes()]))
    return out


@pytest.mark.parametrize("tool_axis", ["x", "z"])
def test_frames_turn_no_more_than_the_spray_direction(tool_axis: str) -> None:
    for program in [_crossing_stroke(), *_demo_like()]:
        rot = program_tool_rotation(program, tool_axis)
        assert np.all(_excess_turn(rot, program) <= TOL_RAD)
        # the tool axis is still the spray direction
        axis = np.eye(3)["xz".index(tool_axis) * 2]
        assert np.allclose(rot.apply(axis), program.poses[:, 3:6], atol=1e-9)


def test_the_crossing_stroke_flips_without_transport() -> None:
    """The test stroke is a hard case: per-pose minimal rotations flip the roll on it."""
    program = _crossing_stroke()
    old = tool_rotation(program.poses[:, 3:6], "x")
    assert np.rad2deg(_excess_turn(old, program).max()) > 90.0


def test_transport_matches_a_slow_composition() -> None:
    program = _crossing_stroke()
    d = program.poses[:, 3:6]
    fast = transported_frames(d, program.stroke_index)
    frame = tool_rotation(d[:1], "x")[0]
    for i in range(1, len(d)):
        step = Rotation.from_matrix(minimal_rotations(d[i - 1], d[i])[0])
        frame = step * frame
        assert (frame.inv() * fast[i]).magnitude() < 1e-9


def test_strokes_start_from_the_minimal_rotation() -> None:
    d1 = np.array([[0.0, 0.0, -1.0], [0.0, 0.3, -1.0]]) / np.array([[1.0], [np.hypot(0.3, 1)]])
    program = Program.from_strokes([np.hstack([np.zeros((2, 3)), d1])] * 2)
    rot = program_tool_rotation(program)
    start = tool_rotation(d1[:1])[0]
    assert (rot[2].inv() * start).magnitude() < 1e-12


def test_writers_emit_the_transported_frames() -> None:
    program = _crossing_stroke()
    rapid = format_rapid(program, clearance_mm=0.0)
    quats = [
        np.array([float(v) for v in m.split(",")])
        for m in re.findall(r"\],\[([-0-9.,]+)\],\[0,0,0,0\]", rapid)
    ]
    rot = Rotation.from_quat(np.array([[q[1], q[2], q[3], q[0]] for q in quats]))
    assert np.all(_excess_turn(rot, program) <= np.deg2rad(0.05))
    src, _ = format_krl(program, clearance_mm=0.0)
    assert src.count("LIN {") + src.count("PTP {") == program.num_poses
    rows = format_csv(program)[0].splitlines()[1:]
    q = np.array([[float(v) for v in r.split(",")[7:11]] for r in rows])
    rot = Rotation.from_quat(q[:, [1, 2, 3, 0]])
    assert np.all(_excess_turn(rot, program) <= np.deg2rad(0.01))
