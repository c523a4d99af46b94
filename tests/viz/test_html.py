"""The offline HTML viewer: self-contained page, display decimation, and a real headless browser."""

from __future__ import annotations

import re
import shutil
import subprocess

import numpy as np
import pytest
import trimesh

from paintnet.program import Program
from paintnet.viz.compare import compare_html
from paintnet.viz.html import Scene, decimate_for_display, format_html, write_html

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None,
    reason="chromium not installed (scripts/setup.sh --dev runs apt-get install -y chromium)",
)


def _program() -> Program:
    x = np.linspace(-400, 400, 30)
    strokes = [
        np.column_stack([x, np.full(30, y), np.full(30, 300.0), np.tile([0, 0, -1.0], (30, 1))])
        for y in (-200.0, 0.0, 200.0)
    ]
    return Program.from_strokes(strokes + [np.array([[500.0, 0, 0, -1, 0, 0]])])


def _mesh() -> trimesh.Trimesh:
    return trimesh.creation.box(extents=(1000, 600, 600))


def test_page_is_self_contained():
    m = _mesh()
    page = format_html([Scene("s", _program(), np.ones(len(m.vertices)))], m.vertices, m.faces)
    assert "<script src" not in page and "http://" not in page and "https://" not in page
    assert "<link" not in page and "@import" not in page
    assert page.count("</script>") == 2  # the data block and the inline viewer
    with pytest.raises(ValueError, match="thickness"):
        format_html([Scene("s", _program(), np.ones(3))], m.vertices, m.faces)


def test_decimation_reduces_faces_and_keeps_the_shape():
    m = trimesh.creation.icosphere(subdivisions=5, radius=500.0)
    vals = m.vertices[:, 2].copy()
    v, f, (t,) = decimate_for_display(m.vertices, m.faces, 3000, [vals])
    assert 200 < len(f) <= 3000
    assert f.max() < len(v) and len(t) == len(v)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 500.0, rtol=0.05)
    np.testing.assert_allclose(t, v[:, 2], atol=60.0)  # averaged like the positions
    same = decimate_for_display(m.vertices, m.faces, 10**6)
    assert same[1].shape == m.faces.shape


def _run_chromium(tmp_path, page, extra: tuple[str, ...] = ()) -> tuple[str, str]:
    cmd = [
        CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run",
        f"--user-data-dir={tmp_path / 'profile'}", "--enable-logging=stderr", "--v=0",
        "--window-size=800,600", *extra, "--dump-dom", page.resolve().as_uri(),
    ]  # fmt: skip
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    status = re.search(r'data-status="([^"]*)"', res.stdout)
    console = [ln for ln in res.stderr.splitlines() if "CONSOLE" in ln]
    return (status.group(1) if status else ""), "\n".join(console)


@needs_chromium
def test_viewer_draws_the_part_in_a_headless_browser(tmp_path):
    m = _mesh()
    page = write_html(
        tmp_path / "view.html", _program(), m.vertices, m.faces, np.abs(m.vertices[:, 0])
    )
    status, console = _run_chromium(tmp_path, page)
    assert console == ""  # the page logs nothing unless something went wrong
    assert status == f"ok:{len(m.faces)}"


@needs_chromium
def test_compare_page_draws_both_panels(tmp_path):
    m = _mesh()
    prog = _program()
    segs = Program.from_strokes([s[i : i + 4] for s in prog.strokes()[:3] for i in range(0, 27, 3)])
    page = compare_html(tmp_path / "cmp.html", segs, prog, m.vertices, m.faces)
    status, console = _run_chromium(tmp_path, page)
    assert console == ""
    assert status == f"ok:{2 * len(m.faces)}"


@needs_chromium
def test_browser_check_catches_a_broken_page(tmp_path):
    """The check is not vacuous: a page whose data is corrupt reports an error."""
    m = _mesh()
    page = tmp_path / "broken.html"
    text = format_html([Scene("s", _program())], m.vertices, m.faces)
    page.write_text(text.replace('"faces": "', '"faces": "!!', 1))
    status, console = _run_chromium(tmp_path, page)
    assert status.startswith("error:") and "Uncaught" in console


_INTERACT = """<script>
setTimeout(function () {
  var cv = document.querySelector("canvas");
  cv.dispatchEvent(new MouseEvent("mousedown", {clientX: 100, clientY: 100, bubbles: true}));
  window.dispatchEvent(new MouseEvent("mousemove", {clientX: 180, clientY: 140}));
  window.dispatchEvent(new MouseEvent("mouseup", {}));
  cv.dispatchEvent(new MouseEvent("mousedown", {clientX: 100, clientY: 100, shiftKey: true}));
  window.dispatchEvent(new MouseEvent("mousemove", {clientX: 120, clientY: 90}));
  window.dispatchEvent(new MouseEvent("mouseup", {}));
  cv.dispatchEvent(new WheelEvent("wheel", {deltaY: -200, bubbles: true, cancelable: true}));
  var box = document.getElementById("show-arrows");
  box.checked = false;
  box.dispatchEvent(new Event("change"));
  window.dispatchEvent(new KeyboardEvent("keydown", {key: "r"}));
  setTimeout(function () {
    if (document.title.indexOf("error") < 0) document.title = "interacted:" + document.title;
    document.body.setAttribute("data-status", document.title);
  }, 300);
}, 50);
</script>
</body>"""


@needs_chromium
def test_orbit_pan_zoom_toggle_and_reset_run_without_errors(tmp_path):
    m = _mesh()
    page = tmp_path / "interact.html"
    text = format_html([Scene("a", _program()), Scene("b", _program())], m.vertices, m.faces)
    page.write_text(text.replace("</body>", _INTERACT))
    status, console = _run_chromium(tmp_path, page, ("--virtual-time-budget=5000",))
    assert console == ""
    assert status == f"interacted:ok:{2 * len(m.faces)}"
