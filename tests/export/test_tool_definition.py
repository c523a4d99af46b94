"""The tool definitions written into RAPID and KRL describe the gun the reach check used."""

from __future__ import annotations

import re

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from paintnet.export.krl import format_krl
from paintnet.export.rapid import format_rapid
from paintnet.export.tool import tool_in_flange
from paintnet.program import Program


def _program() -> Program:
    n = 5
    p = np.stack([np.zeros(n), np.linspace(0, 200, n), np.zeros(n)], axis=1)
    return Program.from_strokes([np.hstack([p, np.tile([1.0, 0.0, 0.0], (n, 1))])])


def _rapid_tool(text: str) -> tuple[np.ndarray, Rotation]:
    m = re.search(r"PERS tooldata tPaintGun := \[TRUE,\[\[([^\]]+)\],\[([^\]]+)\]\]", text)
    assert m, text
    xyz = np.array([float(v) for v in m.group(1).split(",")])
    w, x, y, z = (float(v) for v in m.group(2).split(","))
    return xyz, Rotation.from_quat([x, y, z, w])


def _krl_tool(dat: str) -> tuple[np.ndarray, Rotation]:
    m = re.search(r"DECL FRAME TOOL_GUN=\{([^}]+)\}", dat)
    assert m, dat
    vals = dict(part.split() for part in m.group(1).split(","))
    xyz = np.array([float(vals[k]) for k in "XYZ"])
    abc = [float(vals[k]) for k in "ABC"]
    return xyz, Rotation.from_euler("ZYX", abc, degrees=True)


@pytest.mark.parametrize("angle", [0.0, 45.0, 90.0])
def test_rapid_and_krl_tools_put_the_spray_axis_at_the_head_angle(angle: float) -> None:
    program = _program()
    rapid = format_rapid(program, gun_length_mm=300.0, gun_angle_deg=angle)
    src, dat = format_krl(program, gun_length_mm=300.0, gun_angle_deg=angle)
    assert "$TOOL = TOOL_GUN" in src and "TOOL_DATA[TOOL_NO]" not in src
    spray = np.array([np.sin(np.radians(angle)), 0.0, np.cos(np.radians(angle))])
    xyz, rot = _rapid_tool(rapid)
    assert np.allclose(xyz, [0, 0, 300])
    assert np.allclose(rot.apply([0, 0, 1]), spray, atol=1e-5)  # ABB: tool z sprays
    xyz, rot = _krl_tool(dat)
    assert np.allclose(xyz, [0, 0, 300])
    assert np.allclose(rot.apply([1, 0, 0]), spray, atol=1e-5)  # KUKA: tool X sprays
    # Both name the same frame: KRL's is RAPID's with X along the spray.
    assert np.allclose(rot.as_matrix(), tool_in_flange(300.0, angle, "x")[1].as_matrix(), atol=1e-5)


def test_without_a_gun_the_programs_reference_the_controllers_tool() -> None:
    rapid = format_rapid(_program())
    src, dat = format_krl(_program())
    assert "PERS tooldata" not in rapid and "TOOL_GUN" not in dat + src
    assert "$TOOL = TOOL_DATA[TOOL_NO]" in src


def test_the_robot_models_tcp_is_the_exported_tool() -> None:
    pin = pytest.importorskip("pinocchio")
    from paintnet.robot import Gun, load_robot

    robot = load_robot("irb6640", gun=Gun(300.0, 40.0, 60.0))
    frames = robot.model.frames
    flange = frames[robot.flange_frame].placement
    tcp = frames[robot.tcp_frame].placement
    rel = flange.inverse() * tcp
    assert isinstance(rel, pin.SE3)
    xyz, rot = tool_in_flange(300.0, 60.0, "z")
    assert np.allclose(np.asarray(rel.translation) * 1000.0, xyz, atol=1e-9)
    assert np.allclose(np.asarray(rel.rotation), rot.as_matrix(), atol=1e-12)
    written, wrot = _rapid_tool(format_rapid(_program(), gun_length_mm=300.0, gun_angle_deg=60.0))
    assert np.allclose(written, xyz) and np.allclose(wrot.as_matrix(), rot.as_matrix(), atol=1e-5)


def test_export_cli_writes_the_tool_and_refuses_an_angle_without_a_length(tmp_path, capsys) -> None:
    from paintnet.cli import main
    from paintnet.io.trajectory import write_trajectory

    write_trajectory(tmp_path / "trajectory.txt", _program())
    base = ["export", "--trajectory", str(tmp_path / "trajectory.txt"), "--format", "rapid"]
    out = tmp_path / "p.mod"
    assert main([*base, "--gun-length-mm", "250", "--gun-angle-deg", "90", "--out", str(out)]) == 0
    xyz, rot = _rapid_tool(out.read_text())
    assert np.allclose(xyz, [0, 0, 250]) and np.allclose(rot.apply([0, 0, 1]), [1, 0, 0], atol=1e-5)
    capsys.readouterr()
    assert main([*base, "--gun-angle-deg", "90", "--out", str(tmp_path / "q.mod")]) == 2
    err = capsys.readouterr().err.strip()
    assert "--gun-length-mm" in err and "\n" not in err
    assert not (tmp_path / "q.mod").exists()
