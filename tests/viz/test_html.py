"""Display decimation and the ``paintnet view`` / before-after HTML pages (the 3-D viewer)."""

from __future__ import annotations

import json
import re

import numpy as np
import trimesh

from paintnet.program import Program
from paintnet.viz.compare import compare_html
from paintnet.viz.html import decimate_for_display, display_clusters, write_html


def _program() -> Program:
    x = np.linspace(-400, 400, 30)
    strokes = [
        np.column_stack([x, np.full(30, y), np.full(30, 300.0), np.tile([0, 0, -1.0], (30, 1))])
        for y in (-200.0, 0.0, 200.0)
    ]
    return Program.from_strokes(strokes + [np.array([[500.0, 0, 0, -1, 0, 0]])])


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


def test_cluster_means_are_area_weighted():
    m = trimesh.creation.icosphere(subdivisions=4, radius=500.0)
    c = display_clusters(m.vertices, m.faces, 1000)
    w = np.random.default_rng(0).uniform(0.5, 2.0, len(m.vertices))
    x = np.random.default_rng(1).uniform(0, 10, len(m.vertices))
    k = int(c.cluster[0])
    members = c.cluster == k
    assert np.isclose(c.mean(x, w)[k], (w[members] * x[members]).sum() / w[members].sum())
    assert np.isclose((c.mean(x, w) * c.total(w)).sum(), (x * w).sum())  # area-weighted total kept


def _data(page: str) -> dict:
    m = re.search(r'id="paintnet-view-data">(.*?)</script>', page, re.S)
    assert m is not None
    return json.loads(m.group(1))


def test_write_html_and_compare_pages_are_layers_of_the_3d_view(tmp_path):
    m = trimesh.creation.box(extents=(1000, 600, 600))
    film = np.abs(m.vertices[:, 0])
    page = write_html(tmp_path / "v.html", _program(), m.vertices, m.faces, film).read_text()
    (layer,) = _data(page)["layers"]
    assert layer["film"]["frames"] == 1 and not layer["film"]["played"]
    assert abs(layer["film"]["max_um"] - film.max()) < 1e-3 * film.max()
    segs = Program.from_strokes([s[i : i + 4] for s in _program().strokes()[:3] for i in (0, 9)])
    cmp = compare_html(tmp_path / "c.html", segs, _program(), m.vertices, m.faces)
    names = [L["name"] for L in _data(cmp.read_text())["layers"]]
    assert names == ["after: 4 strokes", "before: 6 strokes"]
