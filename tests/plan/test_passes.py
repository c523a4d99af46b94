"""Added-pass patches (faces grouped by facing) and the learned tilt of the sketch hint."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from paintnet.program import Program
from paintnet.sim import SprayParams, paintable_mask, prepare_surface


def _l_prism(h=300.0):
    """A closed L-shaped prism (600 x 500 mm, legs 200 mm): one concave vertical edge."""
    poly = [(0, 0), (600, 0), (600, 200), (200, 200), (200, 500), (0, 500), (0, 200)]
    n = len(poly)
    v = [(x, y, 0.0) for x, y in poly] + [(x, y, h) for x, y in poly]
    caps = [(0, 1, 2), (0, 2, 3), (0, 3, 6), (6, 3, 4), (6, 4, 5)]
    f = [(c, b, a) for a, b, c in caps] + [(a + n, b + n, c + n) for a, b, c in caps]
    for i in range(n):
        j = (i + 1) % n
        f += [(i, j, j + n), (i, j + n, i + n)]
    return trimesh.Trimesh(np.array(v, float), np.array(f), process=False)


def _slow_patches(surface, mask, axes, convex_edges=False):
    """Union-find over faces touching the mask (same facing, shared edge); per patch its masked
    vertices and the angle-weighted mean of its faces' normals there, one vertex at a time; plus
    the vertices of concave sharp edges (the far vertex of one face above the other's plane),
    grouped by their own normals' facing and connectivity, with their own normals."""
    from paintnet.plan.passes import CREASE_DEG, facing_directions
    from paintnet.sim.surface import face_normals_angles

    faces = [i for i, f in enumerate(surface.faces) if any(mask[v] for v in f)]
    fn, ang = face_normals_angles(surface.vertices, surface.faces[faces])
    dirs = facing_directions(axes)
    facing = {fi: int(np.argmax(dirs @ fn[k])) for k, fi in enumerate(faces)}
    normal = {fi: fn[k] for k, fi in enumerate(faces)}
    parent = {fi: fi for fi in faces}

    def root(x):
        while parent[x] != x:
            x = parent[x]
        return x

    by_edge: dict[tuple[int, int], list[int]] = {}
    for fi in faces:
        f = surface.faces[fi].tolist()
        for a, b in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0])):
            by_edge.setdefault((min(a, b), max(a, b)), []).append(fi)
    concave, convex = set(), set()
    for edge, group in by_edge.items():
        for a, b in zip(group, group[1:], strict=False):
            if facing[a] == facing[b]:
                parent[root(a)] = root(b)
            far = [v for v in surface.faces[b].tolist() if v not in edge][0]
            above = (surface.vertices[far] - surface.vertices[edge[0]]) @ normal[a] > 1e-6
            if normal[a] @ normal[b] < math.cos(math.radians(CREASE_DEG)):
                (concave if above else convex).update(v for v in edge if mask[v])
    if convex_edges:
        concave = convex
    out = {}
    for k, fi in enumerate(faces):
        acc = out.setdefault(root(fi), {})
        for c, v in enumerate(surface.faces[fi].tolist()):
            if mask[v]:
                acc[v] = acc.get(v, np.zeros(3)) + fn[k] * ang[k, c]
    result = [{v: n / np.linalg.norm(n) for v, n in acc.items()} for acc in out.values() if acc]
    result = [] if convex_edges else result
    vbin = {v: int(np.argmax(dirs @ surface.normals[v])) for v in concave}
    vparent = {v: v for v in concave}

    def vroot(x):
        while vparent[x] != x:
            x = vparent[x]
        return x

    for a, b in by_edge:
        if a in concave and b in concave and vbin[a] == vbin[b]:
            vparent[vroot(a)] = vroot(b)
    groups: dict[int, dict] = {}
    for v in concave:
        groups.setdefault(vroot(v), {})[v] = surface.normals[v]
    return result + list(groups.values())


def _as_sets(patch_list):
    return sorted((tuple(sorted(p.keys())), p) for p in patch_list)  # sorted by their vertex sets


@pytest.mark.parametrize("convex_edges", [False, True])
@pytest.mark.parametrize("part", ["box", "cylinder", "l_prism"])
def test_patches_equal_the_slow_face_grouping(part, convex_edges, box, surface, rng):
    from paintnet.plan.passes import patches

    if part == "box":
        surf = surface
    elif part == "cylinder":
        surf = prepare_surface(trimesh.creation.cylinder(150.0, 300.0, sections=24), SprayParams())
    else:
        surf = prepare_surface(_l_prism(), SprayParams())
    mask = rng.uniform(size=surf.num_vertices) < 0.7
    axes = np.linalg.qr(rng.normal(size=(3, 3)))[0] if part == "cylinder" else np.eye(3)
    got = patches(surf, mask, axes, convex_edges)
    fast = [dict(zip(idx.tolist(), nrm, strict=True)) for idx, nrm in got]
    slow = _slow_patches(surf, mask, axes, convex_edges)
    assert len(slow) > 0
    assert len(fast) == len(slow)
    for (ka, a), (kb, b) in zip(_as_sets(fast), _as_sets(slow), strict=True):
        assert ka == kb
        np.testing.assert_allclose([a[v] for v in ka], [b[v] for v in kb], atol=1e-9)


def test_box_edges_belong_to_each_face_and_take_its_normal(surface):
    from paintnet.plan.passes import patches

    got = patches(surface, np.ones(surface.num_vertices, dtype=bool), np.eye(3))
    assert len(got) == 6  # one patch per side: no patch of edge or corner vertices
    count = np.zeros(surface.num_vertices, dtype=int)
    for idx, nrm in got:
        count[idx] += 1
        axis = np.abs(nrm).sum(axis=0).argmax()
        np.testing.assert_allclose(np.abs(nrm[:, axis]), 1.0, atol=1e-12)
    # vertices on an edge (blended normal) are in two sides' patches, corners in three
    blended = np.abs(surface.normals).max(axis=1) < 1.0 - 1e-9
    assert (count[~blended] == 1).all() and (count[blended] >= 2).all()
    assert (count == 3).sum() == 8


def test_a_concave_edge_keeps_its_own_patch_along_the_blended_normal():
    from paintnet.plan.passes import patches

    surf = prepare_surface(_l_prism(), SprayParams())
    got = patches(surf, np.ones(surf.num_vertices, dtype=bool), np.eye(3))
    sides = [(i, n) for i, n in got if np.isclose(np.abs(n).max(axis=1), 1.0, atol=1e-9).all()]
    assert len(sides) == 8  # 6 sides (x = 0 in two collinear quads, joined) + 2 caps
    inside = [(i, n) for i, n in got if not np.isclose(np.abs(n).max(axis=1), 1.0).all()]
    # the inside corner's vertices (only those), along its blended normal; its two end points
    # (corners with the caps) blend the cap's normal in and form patches of their own
    idx = np.concatenate([i for i, _ in inside])
    np.testing.assert_allclose(surf.vertices[idx, :2], np.tile([200.0, 200.0], (len(idx), 1)))
    main = max(inside, key=lambda p: len(p[0]))
    np.testing.assert_allclose(main[1], np.tile([math.sqrt(0.5)] * 2 + [0.0], (len(main[0]), 1)))
    assert len(main[0]) == len(idx) - 2 and len(inside) == 3


def test_region_passes_on_a_box_spray_along_the_side_normals(box, surface):
    from paintnet.plan.passes import region_passes
    from paintnet.plan.refine import nozzle_clear

    params = SprayParams()
    mask = paintable_mask(surface, params.standoff_mm)
    out = region_passes(surface, mask, np.eye(3), 70.0, 20.0, params.standoff_mm, extend_mm=50.0)
    d = np.concatenate([p[:, 3:] for p in out])
    # every pose sprays along a side's inward normal (none along an edge's 45° blend)
    np.testing.assert_allclose(np.abs(d).max(axis=1), 1.0, atol=1e-9)
    p = np.concatenate([q[:, :3] for q in out])
    assert nozzle_clear(surface.occluder, p, d, params.standoff_mm).all()


def _stroke(x0, x1, y, z, d):
    x = np.linspace(x0, x1, 25)
    d = np.asarray(d, float) / np.linalg.norm(d)
    return np.concatenate([np.stack([x, np.full_like(x, y), np.full_like(x, z)], 1),
                           np.tile(d, (len(x), 1))], 1)  # fmt: skip


def test_refine_marks_directions_pulled_to_the_cone_as_not_learned(box, surface):
    from paintnet.plan.refine import RefineConfig, refine_program

    params = SprayParams()
    paintable = paintable_mask(surface, params.standoff_mm)
    t10, t70 = math.radians(10.0), math.radians(70.0)
    sketch = Program.from_strokes(
        [
            _stroke(-200, 200, -60, 130, [0.0, math.sin(t10), -math.cos(t10)]),  # in the cone
            _stroke(-200, 200, 60, 130, [0.0, math.sin(t70), -math.cos(t70)]),  # outside it
        ]
    )
    cfg = RefineConfig(keep_tilt_deg=60.0)
    refined, stats, learned = refine_program(
        sketch, box, surface, paintable, params.standoff_mm, cfg
    )
    assert learned.shape == (refined.num_poses,)
    assert stats["learned_direction_poses"] == int(learned.sum())
    ids = refined.stroke_ids[refined.stroke_index]
    assert learned[ids == 0].all() and not learned[ids == 1].any()
    tilt = np.degrees(np.arccos(np.clip(-refined.poses[ids == 1, 5], -1, 1)))
    np.testing.assert_allclose(tilt, cfg.keep_tilt_deg, atol=0.5)  # the edge, not the learned 70°


def test_hint_aims_with_learned_directions_only():
    from paintnet.plan.pipeline import travel_hint

    t20 = math.radians(20.0)
    prog = Program.from_strokes(
        [_stroke(-200, 200, 0, 0, [0.0, math.sin(t20), -math.cos(t20)]),
         _stroke(-200, 200, 10, 0, [0.0, -0.5, -math.sqrt(0.75)])]
    )  # fmt: skip
    learned = np.repeat([True, False], 25)
    pts = np.array([[0.0, 5.0, 0.0]])
    inward = np.array([[0.0, 0.0, -1.0]])
    only = travel_hint(prog, 100.0, 30.0, learned=learned).aim(pts, inward)
    np.testing.assert_allclose(only[0], [0.0, math.sin(t20), -math.cos(t20)], atol=1e-9)
    both = travel_hint(prog, 100.0, 30.0).aim(pts, inward)
    mean = prog.poses[:, 3:].mean(axis=0)
    np.testing.assert_allclose(both[0], mean / np.linalg.norm(mean), atol=1e-9)
    nothing = travel_hint(prog, 100.0, 30.0, learned=np.zeros(50, bool)).aim(pts, inward)
    np.testing.assert_allclose(nothing, inward)


def test_box_convex_edge_patches_follow_the_blended_normals(surface):
    from paintnet.plan.passes import patches

    got = patches(surface, np.ones(surface.num_vertices, dtype=bool), np.eye(3), True)
    blended = np.abs(surface.normals).max(axis=1) < 1.0 - 1e-9
    idx = np.concatenate([i for i, _ in got])
    assert set(idx.tolist()) == set(np.flatnonzero(blended).tolist())  # each edge vertex once
    assert len(got) == 12 + 8  # the box's edges and its corners
    for i, n in got:
        np.testing.assert_allclose(n, surface.normals[i])


def test_convex_edge_passes_are_offered_at_their_weight(box, surface):
    from paintnet.plan.complete import CompleteConfig, complete_coverage
    from paintnet.plan.film import FilmOperator

    params = SprayParams()
    targets = paintable_mask(surface, params.standoff_mm)
    op = FilmOperator(surface, params)
    none = complete_coverage(op, [], np.zeros(0, int), targets, np.eye(3),
                             CompleteConfig(convex_edge_weight=0.0))  # fmt: skip
    assert not none.convex_edge.any()
    d = np.concatenate([s[:, 3:] for s in none.strokes])
    np.testing.assert_allclose(np.abs(d).max(axis=1), 1.0, atol=1e-9)  # only face normals
    cheap = complete_coverage(op, [], np.zeros(0, int), targets, np.eye(3),
                              CompleteConfig(convex_edge_weight=0.5))  # fmt: skip
    assert cheap.convex_edge.any() and len(cheap.convex_edge) == len(cheap.strokes)
    for s, e in zip(cheap.strokes, cheap.convex_edge, strict=True):
        tilted = np.abs(s[:, 3:]).max(axis=1) < 0.99  # a box edge's blend: 45° off both faces
        assert tilted.mean() > 0.5 if e else not tilted.any()
