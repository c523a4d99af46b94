"""CAD parts in metres, inches, centimetres and STEP come out in millimetres."""

from __future__ import annotations

import logging
import sys

import numpy as np
import pytest
import trimesh

from paintnet.cli import main
from paintnet.errors import InputError
from paintnet.io.mesh import STEP_TOLERANCE_MM, choose_units, load_mesh, load_point_cloud
from tests.helpers.step import box_step, cylinder_step


def _extent(mesh) -> np.ndarray:
    return np.ptp(np.asarray(mesh.vertices), axis=0)


def test_auto_picks_units_by_size():
    assert choose_units(600.0) == "mm"  # a 600 mm part
    assert choose_units(0.23) == "m"  # the 0.23 m pocket of a CAD export
    assert choose_units(2.5) == "m"
    assert choose_units(5.0) == "in"  # a 5 in part
    assert choose_units(50000.0) == "mm"  # too big for anything smaller: left alone (warned)


@pytest.mark.parametrize(
    ("size", "units", "expected_mm"),
    [
        (0.23, "auto", 230.0),
        (5.0, "auto", 127.0),
        (5.0, "m", 5000.0),
        (23.0, "cm", 230.0),
        (230.0, "auto", 230.0),
        (12.0, "in", 304.8),
    ],
)
def test_meshes_are_scaled_to_millimetres(tmp_path, caplog, size, units, expected_mm):
    path = tmp_path / "part.stl"
    trimesh.creation.box(extents=[size, size / 2, size / 4]).export(path)
    with caplog.at_level(logging.INFO):
        mesh = load_mesh(path, units=units)
    np.testing.assert_allclose(_extent(mesh), [expected_mm, expected_mm / 2, expected_mm / 4],
                               rtol=1e-6)  # fmt: skip
    assert "implausible" not in caplog.text  # the unit was understood: no scale warning
    if units == "auto" and expected_mm != size:
        assert "--units auto reads it in" in caplog.text  # says what it chose


def test_point_clouds_take_units_too(tmp_path):
    pts = np.random.default_rng(0).uniform(0, 0.5, (200, 3))
    np.save(tmp_path / "scan.npy", pts)
    np.testing.assert_allclose(load_point_cloud(tmp_path / "scan.npy", units="auto"), pts * 1000)
    np.testing.assert_allclose(load_point_cloud(tmp_path / "scan.npy", units="in"), pts * 25.4)


def test_plan_raster_of_a_part_in_metres(tmp_path, capsys):
    """What the issue measured: a 0.8 m STL got 'no paintable surface'; with --units it plans."""
    path = tmp_path / "panel.stl"
    trimesh.creation.box(extents=[0.8, 0.5, 0.05]).export(path)
    out = tmp_path / "raster"
    assert main(["plan-raster", "--mesh", str(path), "--units", "m", "--out", str(out)]) == 0
    from paintnet.io.trajectory import read_trajectory

    poses = read_trajectory(out / "trajectory.txt").poses
    assert np.ptp(poses[:, 0]) > 500  # mm, in the part's frame


@pytest.mark.parametrize(("unit", "size"), [("mm", (800.0, 400.0, 300.0)), ("m", (0.8, 0.4, 0.3))])
def test_step_files_load_in_millimetres(tmp_path, unit, size):
    pytest.importorskip("cascadio")
    path = tmp_path / "box.step"
    path.write_text(box_step(size, unit))
    mesh = load_mesh(path, units="auto")
    np.testing.assert_allclose(_extent(mesh), [800.0, 400.0, 300.0], rtol=1e-5)
    assert mesh.is_watertight and mesh.volume > 0  # B-rep faces stitched, outward
    np.testing.assert_allclose(mesh.area, 2 * (800 * 400 + 800 * 300 + 400 * 300), rtol=1e-5)
    assert mesh.metadata["paintnet"]["units"] == "step"


@pytest.mark.parametrize(("unit", "r", "h"), [("mm", 100.0, 200.0), ("m", 0.1, 0.2)])
def test_step_curves_are_tessellated_within_the_stated_tolerance(tmp_path, unit, r, h):
    """The chord error is in millimetres whatever unit the file declares."""
    pytest.importorskip("cascadio")
    path = tmp_path / "cyl.step"
    path.write_text(cylinder_step(r, h, unit))
    mesh = load_mesh(path)
    v = np.asarray(mesh.vertices)
    np.testing.assert_allclose(np.linalg.norm(v[:, :2], axis=1), 100.0, atol=1e-3)  # on the CAD
    np.testing.assert_allclose(np.ptp(v[:, 2]), 200.0, rtol=1e-6)
    # the worst gap between a triangle and the surface: at the middle of each rim chord
    rim = v[np.abs(v[:, 2]) < 1e-6]
    angles = np.sort(np.arctan2(rim[:, 1], rim[:, 0]))
    gaps = np.diff(np.concatenate([angles, angles[:1] + 2 * np.pi]))
    chord_error_mm = 100.0 * (1 - np.cos(gaps.max() / 2))
    assert chord_error_mm <= STEP_TOLERANCE_MM
    assert chord_error_mm > STEP_TOLERANCE_MM / 10  # not absurdly fine either (a big mesh)
    assert mesh.is_watertight and mesh.volume > 0
    np.testing.assert_allclose(mesh.volume, np.pi * 100.0**2 * 200.0, rtol=1e-3)


def test_step_through_the_cli(tmp_path, capsys):
    pytest.importorskip("cascadio")
    path = tmp_path / "box.stp"
    path.write_text(box_step((0.8, 0.4, 0.3), "m"))
    assert main(["plan-raster", "--mesh", str(path), "--out", str(tmp_path / "raster")]) == 0
    assert main(["inspect", str(path), "--json"]) == 0
    assert '"faces": 12' in capsys.readouterr().out


def test_step_without_the_cad_extra(tmp_path, monkeypatch):
    path = tmp_path / "box.step"
    path.write_text(box_step((800.0, 400.0, 300.0)))
    monkeypatch.setitem(sys.modules, "cascadio", None)  # import cascadio -> ImportError
    with pytest.raises(InputError, match=r"cad extra.*paintnet\[cad\]") as e:
        load_mesh(path)
    assert "\n" not in str(e.value)


def test_broken_step_is_an_input_error(tmp_path):
    pytest.importorskip("cascadio")
    path = tmp_path / "broken.step"
    path.write_text(
        "ISO-10303-21;\nHEADER;\nENDSEC;\nDATA;\n#1=FOO();\nENDSEC;\nEND-ISO-10303-21;\n"
    )
    with pytest.raises(InputError, match="STEP"):
        load_mesh(path)


def test_what_opencascade_prints_goes_into_the_one_line(tmp_path, capfd):
    """OpenCASCADE prints 'Error: Failed to transfer STEP data' on the process's stderr; it
    is caught and becomes part of the refusal, so the command's stderr stays one line."""
    pytest.importorskip("cascadio")
    path = tmp_path / "broken.step"
    path.write_text(
        "ISO-10303-21;\nHEADER;\nENDSEC;\nDATA;\n#1=FOO();\nENDSEC;\nEND-ISO-10303-21;\n"
    )
    with pytest.raises(InputError, match=r"OpenCASCADE: .*Failed to transfer") as e:
        load_mesh(path)
    assert "\n" not in str(e.value)
    out, err = capfd.readouterr()
    assert out == "" and err == ""
    good = tmp_path / "box.step"
    good.write_text(box_step((800.0, 400.0, 300.0)))
    assert len(load_mesh(good).faces) == 12  # stdout and stderr are given back afterwards
    print("still here")
    assert capfd.readouterr().out == "still here\n"
