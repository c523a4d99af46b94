"""The interactive 3-D view (three.js): page data, film playback, size, and a real browser.

The browser tests run headless Chromium with WebGL in software (SwiftShader); they skip when
chromium is not installed (``scripts/setup.sh --dev`` installs it; CI does).
"""

from __future__ import annotations

import base64
import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import trimesh

from paintnet.program import Program, Timing
from paintnet.sim import SprayParams, prepare_surface, simulate_thickness
from paintnet.viz.html import display_clusters
from paintnet.viz.view3d import Layer, build_view, film_frames, view_page, write_view
from tests.viz.test_html import _program

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None,
    reason="chromium not installed (scripts/setup.sh --dev runs apt-get install -y chromium)",
)
DATA = Path(__file__).parent / "data"
REFERENCE = DATA / "view3d_box.png"
WINDOW = (800, 600)


def _timing(prog: Program) -> Timing:
    """Speeds varying along every stroke (as a plan's)."""
    return Timing.per_pose_speed(np.linspace(250.0, 550.0, prog.num_poses).tolist())


@pytest.fixture(scope="module")
def box():
    mesh = trimesh.creation.box(extents=(1000, 600, 600))
    params = SprayParams()
    return mesh, prepare_surface(mesh, params), params


def _decode(film: dict, nv: int) -> np.ndarray:
    q = np.frombuffer(base64.b64decode(film["data"]), dtype="<u2").reshape(film["frames"], nv)
    return q * film["scale_um"]


def test_frames_are_the_simulators_film_laid_stroke_by_stroke(box):
    mesh, surface, params = box
    prog = _program()
    timing = _timing(prog)
    film = simulate_thickness(surface, prog, params, timing)
    fr = film_frames(surface, prog, timing, params, max_frames=40)
    assert len(fr.films) <= 40 and len(fr.films) >= prog.num_strokes
    np.testing.assert_allclose(fr.films[-1], film, rtol=1e-9, atol=1e-9 * film.max())
    assert (np.diff(fr.films, axis=0) >= -1e-12).all()  # film only grows
    assert (np.diff(fr.time_s) >= 0).all() and fr.time_s[-1] <= timing.cycle_time_s(prog)
    assert list(np.unique(fr.stroke)) == list(range(prog.num_strokes))
    # more strokes than frames: strokes share frames, the end is the same film
    few = film_frames(surface, prog, timing, params, max_frames=2)
    assert len(few.films) == 2
    np.testing.assert_allclose(few.films[-1], film, rtol=1e-9, atol=1e-9 * film.max())
    # on a reduced display mesh each vertex is its cluster's area-weighted mean
    cl = display_clusters(surface.vertices, surface.faces, 2000)
    red = film_frames(surface, prog, timing, params, 10, cl)
    np.testing.assert_allclose(red.films[-1], cl.mean(film, surface.vertex_areas), rtol=1e-9)


def test_page_data_quantised_film_and_layers(box):
    mesh, surface, params = box
    prog = _program()
    timing = _timing(prog)
    film = simulate_thickness(surface, prog, params, timing)
    other = Program.from_strokes(prog.strokes()[:2])
    data = build_view(
        [Layer("plan", prog, timing, film, play=True), Layer("sketch", other, visible=False)],
        surface=surface,
        params=params,
        max_faces=4000,
    )
    mesh_d = data["mesh"]
    nv = len(base64.b64decode(mesh_d["weights"])) // 4
    assert mesh_d["reduced"] and nv < surface.num_vertices
    plan, sketch = data["layers"]
    assert sketch["film"] is None and not sketch["visible"] and plan["film"]["played"]
    final = _decode(plan["film"], nv)[-1]
    w = np.frombuffer(base64.b64decode(mesh_d["weights"]), dtype="<f4")
    mean_all = float((film * surface.vertex_areas).sum() / surface.vertex_areas.sum())
    assert abs(float((final * w).sum() / w.sum()) - mean_all) <= 0.01 * mean_all
    assert data["film_scale"]["target_um"] == params.target_film_um
    assert data["robot"] is None  # reserved for the cell check's arm
    with pytest.raises(ValueError, match="film has 3 values"):
        build_view([Layer("p", prog, film_um=np.ones(3))], surface=surface, params=params)


def test_page_is_self_contained(box):
    mesh, surface, params = box
    page = view_page(build_view([Layer("p", _program())], vertices=mesh.vertices, faces=mesh.faces))
    assert "http" not in page and "<script src" not in page and "<link" not in page
    assert "@import" not in page and "import(" not in page
    assert page.count("</script>") == 3  # the data, three.js and the viewer
    assert "OrbitControls" in page and "WebGLRenderer" in page


def test_a_20k_vertex_part_stays_under_20_mb(tmp_path):
    """A 20 000-vertex part with a 40-stroke program laid along the program: under 20 MB."""
    from paintnet.planners import plan_raster

    mesh = trimesh.creation.icosphere(subdivisions=6, radius=600.0)  # 40 962 vertices
    v = mesh.vertices
    keep = v[:, 2] > 0.0  # the upper half: a dome of ~20 k vertices
    faces = mesh.faces[keep[mesh.faces].all(axis=1)]
    used = np.unique(faces)
    remap = np.full(len(v), -1)
    remap[used] = np.arange(len(used))
    part = trimesh.Trimesh(v[used], remap[faces], process=False)
    assert 19_000 <= len(part.vertices) <= 22_000
    params = SprayParams(eval_cell_mm=0.0)  # evaluate every vertex: no clustering
    surface = prepare_surface(part, params)
    assert surface.num_vertices >= len(part.vertices)
    prog = plan_raster(part)
    film = simulate_thickness(surface, prog, params)
    out = write_view(
        tmp_path / "big.html",
        [Layer("plan", prog, film_um=film, play=True), Layer("raster", prog, film_um=film)],
        surface=surface,
        params=params,
    )
    size = out.stat().st_size
    assert size < 20_000_000, size
    data = json.loads(_data_block(out.read_text()))
    assert data["layers"][0]["film"]["frames"] >= 50  # playback still has many frames


def _data_block(page: str) -> str:
    m = re.search(r'id="paintnet-view-data">(.*?)</script>', page, re.S)
    assert m is not None
    return m.group(1)


def _run_chromium(
    tmp_path: Path,
    page: Path,
    hash_: str = "",
    extra: tuple[str, ...] = (),
    window: tuple[int, int] = (480, 360),
) -> tuple[dict[str, str], str, str]:
    """Load ``page`` (with the location hash ``hash_``): its body's data- attributes, the
    console lines, the DOM (or a screenshot: ``extra``)."""
    cmd = [
        CHROMIUM, "--headless", "--no-sandbox", "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run", "--hide-scrollbars",
        f"--user-data-dir={tmp_path / 'profile'}", "--enable-logging=stderr", "--v=0",
        f"--window-size={window[0]},{window[1]}", "--virtual-time-budget=5000", *extra,
        page.resolve().as_uri() + hash_,
    ]  # fmt: skip
    if not any(a.startswith("--screenshot") for a in extra):
        cmd.insert(-1, "--dump-dom")
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=180)
    body = re.search(r"<body([^>]*)>", res.stdout)
    attrs = dict(re.findall(r'data-([a-z-]+)="([^"]*)"', body.group(1))) if body else {}
    console = "\n".join(ln for ln in res.stderr.splitlines() if "CONSOLE" in ln)
    return attrs, console, res.stdout


def _dumped_film(dom: str) -> np.ndarray:
    found = re.findall(r'<pre id="paintnet-film"[^>]*>(.*?)</pre>', dom, re.S)
    assert found, "the page did not dump its film"
    return np.array(json.loads(found[-1]))  # the last: the viewer's source names it too


@needs_chromium
def test_browser_plays_to_the_end_and_shows_the_simulators_film(tmp_path, box):
    mesh, surface, params = box
    prog = _program()
    timing = _timing(prog)
    film = simulate_thickness(surface, prog, params, timing)
    layers = [Layer("plan", prog, timing, play=True)]
    page = write_view(tmp_path / "v.html", layers, surface=surface, params=params, max_frames=24)
    frames = json.loads(_data_block(page.read_text()))["layers"][0]["film"]["frames"]
    attrs, console, dom = _run_chromium(tmp_path, page, "#play=all&dump=film")
    assert console == ""
    assert attrs["status"] == "ok" and attrs["frame"] == attrs["frames"] == str(frames)
    shown = _dumped_film(dom)
    assert shown.shape == film.shape  # a small mesh: every evaluation vertex drawn
    assert np.abs(shown - film).max() <= 0.01 * film.max()
    mean_all = float((film * surface.vertex_areas).sum() / surface.vertex_areas.sum())
    assert abs(float(attrs["film-mean"]) - mean_all) <= 0.01 * mean_all
    # the start of the program shows no film yet, the middle some
    attrs0, _, dom0 = _run_chromium(tmp_path, page, "#play=start&dump=film")
    assert attrs0["status"] == "ok" and attrs0["frame"] == "0" and _dumped_film(dom0).max() == 0


@needs_chromium
def test_browser_check_catches_a_broken_page(tmp_path, box):
    """The check is not vacuous: a page whose film does not fit its mesh reports an error."""
    mesh, surface, params = box
    data = build_view(
        [Layer("plan", _program(), play=True)], surface=surface, params=params, max_frames=4
    )
    data["layers"][0]["film"]["frames"] += 1
    page = tmp_path / "broken.html"
    page.write_text(view_page(data))
    attrs, console, _ = _run_chromium(tmp_path, page, "#play=end")
    assert attrs["status"].startswith("error:") and "Uncaught" in console


def _screenshot(tmp_path: Path, page: Path) -> np.ndarray:
    from PIL import Image

    shot = tmp_path / "shot.png"
    _run_chromium(tmp_path, page, "#play=end", (f"--screenshot={shot}",), WINDOW)
    return np.asarray(Image.open(shot).convert("RGB"), dtype=np.float64)


def _blocks(img: np.ndarray, k: int = 8) -> np.ndarray:
    h, w = (img.shape[0] // k) * k, (img.shape[1] // k) * k
    return img[:h, :w].reshape(h // k, k, w // k, k, 3).mean(axis=(1, 3))


@needs_chromium
def test_screenshot_matches_the_reference_picture(tmp_path, box):
    """A fixed camera renders the finished film like the committed picture (8x8 block means
    within a mean of 6 / 255 per channel), and the picture is no blank page."""
    from PIL import Image

    mesh, surface, params = box
    prog = _program()
    layers = [Layer("plan", prog, _timing(prog), play=True)]
    page = write_view(tmp_path / "v.html", layers, surface=surface, params=params, max_frames=8)
    img = _screenshot(tmp_path, page)
    assert img.shape == (WINDOW[1], WINDOW[0], 3)
    background = np.array([0xF4, 0xF4, 0xF6])
    drawn = np.abs(img - background).sum(axis=2) > 30
    assert drawn[100:].mean() > 0.2  # the part fills a good share of the view
    green = (img[..., 1] > img[..., 2] + 60) & (img[..., 1] > 80)
    assert green.mean() > 0.02  # the film map is there
    if not REFERENCE.exists():  # first run on a new reference: write it, then fail loudly
        DATA.mkdir(exist_ok=True)
        Image.fromarray(img.astype(np.uint8)).save(REFERENCE)
        pytest.fail(f"wrote {REFERENCE}; check it and commit it")
    ref = np.asarray(Image.open(REFERENCE).convert("RGB"), dtype=np.float64)
    diff = np.abs(_blocks(img) - _blocks(ref)).mean(axis=(0, 1))
    assert (diff < 6.0).all(), diff
    # the comparison is not vacuous: the same page without its film differs clearly
    bare = write_view(tmp_path / "bare.html", [Layer("plan", prog)], surface=surface, params=params)
    other = _screenshot(tmp_path, bare)
    assert np.abs(_blocks(other) - _blocks(ref)).mean(axis=(0, 1)).max() > 6.0


@pytest.fixture(scope="module")
def plan_report(tmp_path_factory):
    """``write_plan`` of a small plan (the given sketch kept, no completion) with a keep-out box."""
    from paintnet.plan.keepout import load_keepout
    from paintnet.plan.pipeline import PlanConfig, plan_part
    from paintnet.plan.report import write_plan

    pytest.importorskip("matplotlib")
    root = tmp_path_factory.mktemp("plan")
    mesh = trimesh.creation.box(extents=(600, 400, 300))
    x = np.linspace(-280, 280, 15)
    sketch = Program.from_strokes(
        [
            np.column_stack([x, np.full(15, y), np.full(15, 150.0), np.tile([0, 0, -1.0], (15, 1))])
            for y in (-120.0, 0.0, 120.0)
        ]
    )
    zones = root / "keepout.json"
    zones.write_text(json.dumps({"boxes": [{"min": [250, -200, 100], "max": [300, 200, 150]}]}))
    keepout = load_keepout(zones, len(mesh.faces))
    cfg, params = PlanConfig(baseline=False, do_complete=False), SprayParams()
    res = plan_part(mesh, sketch=sketch, cfg=cfg, params=params, keepout=keepout,
                    progress=lambda m: None)  # fmt: skip
    out = root / "out"
    write_plan(out, res, cfg, params, {"mesh": "part", "keep_out": str(zones)}, mesh=mesh)
    return out, res


@needs_chromium
def test_plan_report_plays_to_the_end_with_the_plans_film(tmp_path, plan_report):
    """The issue's check: report.html of a plan opens with status ok, plays to the end, and its
    final film equals plan.json's (mean over the part) and the simulator's (per vertex) within
    1 %."""
    out, res = plan_report
    page = out / "report.html"
    data = json.loads(_data_block(page.read_text()))
    assert [L["name"] for L in data["layers"]] == ["plan", "sketch"]
    assert data["keep_out"]["boxes"] == [[[250, -200, 100], [300, 200, 150]]]
    attrs, console, dom = _run_chromium(tmp_path, page, "#play=all&dump=film")
    assert console == ""
    assert attrs["status"] == "ok" and attrs["layer"] == "plan"
    assert attrs["frame"] == attrs["frames"] == str(data["layers"][0]["film"]["frames"])
    plan = json.loads((out / "plan.json").read_text())
    mean = plan["final"]["mean_film_all_um"]
    assert abs(float(attrs["film-mean"]) - mean) <= 0.01 * mean
    film = res.films["final"]
    shown = _dumped_film(dom)
    assert not data["mesh"]["reduced"] and shown.shape == film.shape
    assert np.abs(shown - film).max() <= 0.01 * film.max()
