"""Synthetic parts and expert programs: sizes, watertightness, stroke counts, pose geometry."""

from __future__ import annotations

import numpy as np
import pytest

from paintnet.conventions import CATEGORIES
from paintnet.geometry.normalize import max_vertex_distance_mm
from paintnet.synth import generate_sample
from paintnet.synth.generate import build_part

from .checks import pose_checks

STROKE_RANGES = {"cuboids": (6, 6), "windows": (5, 15), "shelves": (6, 34), "containers": (11, 21)}
PAPER_MEANS = {"cuboids": 6.0, "windows": 10.0, "shelves": 20.0, "containers": 16.0}
SEEDS = 30


@pytest.mark.parametrize("category", CATEGORIES)
def test_parts_are_watertight_in_mm_and_strokes_in_range(category):
    counts, dists = [], []
    for i in range(SEEDS):
        part, _ = build_part(category, 7, i)
        mesh = part.mesh
        assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0
        extent = np.ptp(mesh.vertices, axis=0)
        assert 50.0 < extent.max() < 4000.0 and extent.min() > 5.0  # mm, not m
        assert 100 <= len(mesh.faces) <= 20000
        counts.append(len(part.strokes))
        dists.append(max_vertex_distance_mm(mesh.vertices))
    lo, hi = STROKE_RANGES[category]
    assert lo <= min(counts) and max(counts) <= hi
    assert abs(np.mean(counts) - PAPER_MEANS[category]) <= 0.25 * PAPER_MEANS[category]
    assert 750.0 <= np.mean(dists) <= 1250.0  # real categories: 0.88-1.16 m


@pytest.mark.parametrize("category", CATEGORIES)
def test_expert_poses_face_the_surface_from_outside(category):
    for i in range(2):
        mesh, program, _ = generate_sample(category, 3, i)
        sub = program.poses[:: max(1, program.num_poses // 400)]
        c = pose_checks(mesh, sub)
        assert c["dist"].max() < 0.01  # deposit point on the surface
        assert not c["inside"].any()  # nozzle never inside the part
        assert (c["worst"] <= 1e-6).all()  # no face at the deposit point faces away from the gun
        assert (c["mean"] < 0).all()  # the spray meets the surface from outside
        assert (c["hit"] > 119.5).all()  # nothing between the nozzle and the deposit point
        speeds = np.linalg.norm(np.diff(program.poses[:, :3], axis=0), axis=1) / 0.004
        same = program.stroke_index[1:] == program.stroke_index[:-1]
        assert np.percentile(speeds[same], 90) <= 500.0 + 1e-6  # 300-500 mm/s, 4 ms


def test_sample_is_a_function_of_seed_category_and_index():
    a = generate_sample("windows", 11, 4)
    b = generate_sample("windows", 11, 4)
    c = generate_sample("windows", 12, 4)
    assert a[2] == b[2] and np.array_equal(a[1].poses, b[1].poses)
    assert np.array_equal(a[0].vertices, b[0].vertices)
    assert a[2] != c[2] or not np.array_equal(a[1].poses, c[1].poses)
