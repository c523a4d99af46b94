"""The simulator under per-pose timing: pose spacing carries the speed."""

from __future__ import annotations

import numpy as np
import pytest

from paintnet.program import Program, Timing
from paintnet.sim import SprayParams, gun_samples, prepare_surface, simulate_thickness

from .geometry import line_stroke, plate


@pytest.fixture(scope="module")
def surf():
    params = SprayParams(max_edge_mm=1e6)
    return prepare_surface(plate(700, 10), params), params


def test_per_pose_straight_stroke_equals_constant_speed_at_the_implied_speed(surf):
    surface, params = surf
    n, length, s = 31, 600.0, 0.05
    prog = Program.from_strokes([line_stroke(-300, 300, 0, n)])
    v = length / ((n - 1) * s)
    per_pose = simulate_thickness(surface, prog, params, Timing.per_pose(s))
    const = simulate_thickness(surface, prog, params, Timing.constant_speed(v))
    assert per_pose.max() > 5
    assert np.abs(per_pose - const).max() / const.max() < 0.03  # the target
    np.testing.assert_allclose(per_pose, const, rtol=1e-9, atol=1e-9)  # in fact exactly
    half = simulate_thickness(surface, prog, params, Timing.per_pose(s / 2))
    np.testing.assert_allclose(half, per_pose / 2, rtol=1e-9, atol=1e-12)


def test_per_pose_keeps_each_intervals_time_when_spacing_varies(surf):
    """Uneven spacing against the same path cut into 8 sub-poses per interval at S/8."""
    surface, params = surf
    x = np.array([-300.0, -290.0, -200.0, -195.0, 0.0, 10.0, 280.0])
    coarse = line_stroke(0, 1, 0, len(x))
    coarse[:, 0] = x
    m = 8
    fine_x = np.concatenate(
        [np.linspace(a, b, m + 1)[:-1] for a, b in zip(x[:-1], x[1:])] + [x[-1:]]
    )
    fine = line_stroke(0, 1, 0, len(fine_x))
    fine[:, 0] = fine_x
    s = 0.2
    g = gun_samples(Program.from_strokes([coarse]), params, Timing.per_pose(s))
    assert g.dt_s.sum() == pytest.approx((len(x) - 1) * s)
    # the first three intervals end at x = -195; the cells up to x = -190 hold their time
    # plus 5 mm of the next interval (0.2 s over 195 mm)
    assert g.dt_s[g.points[:, 0] < -190].sum() == pytest.approx(3 * s + 5 * s / 195)
    a = simulate_thickness(surface, Program.from_strokes([coarse]), params, Timing.per_pose(s))
    b = simulate_thickness(surface, Program.from_strokes([fine]), params, Timing.per_pose(s / m))
    assert np.abs(a - b).max() / b.max() < 0.03


def test_repeated_poses_are_held_under_per_pose_and_free_at_constant_speed(surf):
    surface, params = surf
    stroke = np.concatenate(
        [line_stroke(-100, 0, 0, 2), line_stroke(0, 0, 0, 3), line_stroke(0, 100, 0, 2)]
    )
    prog = Program.from_strokes([stroke])
    g = gun_samples(prog, params, Timing.per_pose(0.1))
    assert g.dt_s.sum() == pytest.approx(6 * 0.1)  # 6 intervals, 4 of them zero-length pauses
    assert g.dt_s[np.all(g.points == 0.0, axis=1)].sum() == pytest.approx(0.4)
    c = gun_samples(prog, params, Timing.constant_speed(200.0))
    assert c.dt_s.sum() == pytest.approx(200.0 / 200.0)


def test_constant_speed_timing_is_the_default(surf):
    surface, params = surf
    prog = Program.from_strokes([line_stroke(-300, 300, 40, 5), line_stroke(300, -300, -40, 9)])
    a = simulate_thickness(surface, prog, params)
    b = simulate_thickness(surface, prog, params, Timing.constant_speed(params.gun_speed_mm_s))
    np.testing.assert_array_equal(a, b)


def test_per_stroke_speed_scales_each_strokes_film(surf):
    surface, params = surf
    s1, s2 = line_stroke(-300, 300, 150, 5), line_stroke(-300, 300, -150, 5)
    both = Program.from_strokes([s1, s2])
    f = simulate_thickness(surface, both, params, Timing.per_stroke_speed([400.0, 200.0]))
    f1 = simulate_thickness(surface, Program.from_strokes([s1]), params)
    f2 = simulate_thickness(surface, Program.from_strokes([s2]), params)
    np.testing.assert_allclose(f, f1 + 2 * f2, rtol=1e-9, atol=1e-9)


def test_shrunk_expert_segments_score_per_pose_but_starve_at_constant_speed():
    """The issue's measurement: expert λ-segments shrunk ×0.5 about their centres (what a
    prediction short of the expert's looks like) keep the expert's paint under per-pose timing."""
    from paintnet.conventions import SAMPLE_DT_S
    from paintnet.data.preprocess import resample_time_uniform, seconds_per_resampled_pose
    from paintnet.data.segments import make_segments
    from paintnet.sim import segments_program, simulate_part
    from paintnet.synth.generate import generate_sample

    mesh, expert, _ = generate_sample("cuboids", 0, 0)
    poses, sidx = resample_time_uniform(expert.poses, expert.stroke_index, 1000)
    s = seconds_per_resampled_pose(expert.stroke_index, sidx, SAMPLE_DT_S)
    assert s == pytest.approx(SAMPLE_DT_S * (expert.num_poses - 1) / 999, rel=0.01)
    seg = make_segments(poses, sidx, 4, 1).segments
    centre = seg[:, :, :3].mean(axis=1, keepdims=True)
    shrunk = seg.copy()
    shrunk[:, :, :3] = centre + 0.5 * (seg[:, :, :3] - centre)
    params = SprayParams(max_edge_mm=50.0)
    surface = prepare_surface(mesh, params)
    prog = segments_program(shrunk)
    per_pose = simulate_part(
        surface, prog, expert, params, Timing.per_pose(s), Timing.per_pose(SAMPLE_DT_S)
    ).metrics
    const = simulate_part(surface, prog, expert, params).metrics
    assert per_pose["pc_percent"] >= 60.0  # 94 % when written
    assert const["pc_percent"] < 10.0  # 0 % when written: half the path, half the paint
    # per-pose timing gives the prediction the expert's spray time
    assert per_pose["spray_time_s"] == pytest.approx(
        per_pose["reference"]["spray_time_s"], rel=0.02
    )
