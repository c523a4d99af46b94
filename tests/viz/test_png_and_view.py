"""PNG pictures and ``paintnet view`` (matplotlib Agg, headless)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from paintnet.cli import main
from paintnet.io.trajectory import write_trajectory
from paintnet.program import Program
from paintnet.viz.png import render_png, stroke_colours

pytest.importorskip("matplotlib")

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _program() -> Program:
    t = np.linspace(0, 2 * np.pi, 40)
    a = np.column_stack(
        [300 * np.cos(t), 300 * np.sin(t), np.full(40, 400.0), np.tile([0, 0, -1.0], (40, 1))]
    )
    return Program.from_strokes([a[:20], a[19:], a[:1]])


def test_render_png_headless(tmp_path):
    m = trimesh.creation.box(extents=(800, 800, 600))
    out = render_png(tmp_path / "p.png", _program(), m.vertices, m.faces, np.ones(len(m.vertices)))
    data = out.read_bytes()
    assert data.startswith(PNG_MAGIC) and len(data) > 10_000
    only_strokes = render_png(tmp_path / "q.png", _program())
    assert only_strokes.read_bytes().startswith(PNG_MAGIC)


def test_stroke_colours_are_distinct():
    c = stroke_colours(300)
    d = np.linalg.norm(c[:, None] - c[None], axis=-1) + np.eye(300)
    assert d[:12, :12].min() > 0.05  # neighbours in stroke order never look alike


def test_view_cli_png_html_and_before_after(tmp_path, capsys):
    inp = tmp_path / "in"
    inp.mkdir()
    m = trimesh.creation.box(extents=(800, 800, 600))
    m.export(inp / "part.obj")
    prog = _program()
    write_trajectory(inp / "trajectory.txt", prog)
    segs = Program.from_strokes([s for st in prog.strokes()[:2] for s in (st[:4], st[3:7])])
    write_trajectory(inp / "segments.txt", segs)
    np.save(inp / "thickness.npy", np.linspace(0, 20, len(m.vertices)))
    out = tmp_path / "out"
    base = ["view", "--mesh", str(inp / "part.obj"), "--trajectory", str(inp / "trajectory.txt")]
    assert main([*base, "--out", str(out / "a.png")]) == 0
    assert (
        main([*base, "--thickness", str(inp / "thickness.npy"), "--out", str(out / "a.html")]) == 0
    )
    assert main([*base, "--before", str(inp / "segments.txt"), "--out", str(out / "c.png")]) == 0
    assert main([*base, "--before", str(inp / "segments.txt"), "--out", str(out / "c.html")]) == 0
    assert (out / "a.png").read_bytes().startswith(PNG_MAGIC)
    assert "ok:" not in (out / "c.html").read_text()[:200]  # status is set by the page itself
    assert main([*base, "--out", str(out / "a.jpg")]) == 2
    np.save(inp / "bad.npy", np.ones(3))
    assert main([*base, "--thickness", str(inp / "bad.npy"), "--out", str(out / "b.html")]) == 2
    assert "bad.npy" in capsys.readouterr().err


def test_film_picture_is_a_whole_shaded_mesh_when_reduced(tmp_path):
    """A reduced film picture keeps the surface whole (no holes of dropped faces)."""
    from PIL import Image

    from paintnet.viz.film import render_film_png

    m = trimesh.creation.icosphere(subdivisions=5, radius=500.0)
    film = np.clip(m.vertices[:, 2] / 25 + 10, 0, None)
    render_film_png(tmp_path / "f.png", m.vertices, m.faces, film, "t", max_faces=2000)
    img = np.asarray(Image.open(tmp_path / "f.png").convert("RGB")).astype(int)
    h, w = img.shape[:2]
    cy, cx = int(0.71 * h), int(0.278 * w)  # the top view's disc
    patch = img[cy - 40 : cy + 40, cx - 40 : cx + 40]
    assert (patch.sum(axis=2) < 740).all()  # painted film everywhere, no white background
    shade = patch.mean(axis=2)
    assert shade.max() - shade.min() > 20  # shaded, not one flat colour


def test_view_cli_simulate_lays_the_film(tmp_path):
    import json
    import re

    inp = tmp_path / "in"
    inp.mkdir()
    m = trimesh.creation.box(extents=(800, 800, 600))
    m.export(inp / "part.obj")
    write_trajectory(inp / "trajectory.txt", _program())
    out = tmp_path / "v.html"
    argv = ["view", "--mesh", str(inp / "part.obj"), "--trajectory", str(inp / "trajectory.txt")]
    assert main([*argv, "--simulate", "--out", str(out)]) == 0
    block = re.search(r'id="paintnet-view-data">(.*?)</script>', out.read_text(), re.S)
    assert block is not None
    film = json.loads(block.group(1))["layers"][0]["film"]
    assert film["played"] and film["frames"] >= 3 and film["max_um"] > 0
    assert main([*argv, "--simulate", "--out", str(tmp_path / "v.png")]) == 2
