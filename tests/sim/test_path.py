"""Stroke integration: constant speed, sampling independence, dwell, segments as strokes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from paintnet.data.segments import make_segments
from paintnet.errors import InputError
from paintnet.program import Program
from paintnet.sim import (
    SprayParams,
    gun_samples,
    prepare_surface,
    segments_program,
    simulate_thickness,
)

from .geometry import line_stroke, plate


def _arc_stroke(n: int) -> np.ndarray:
    """A gently curved pass (radius 1500 mm, 40°) whose gun tilts as it goes."""
    a = np.linspace(-math.radians(20), math.radians(20), n)
    s = np.zeros((n, 6))
    s[:, 0] = 1500 * np.sin(a)
    s[:, 1] = 1500 * (1 - np.cos(a)) - 60
    tilt = 0.3 * np.sin(3 * a)
    s[:, 3:] = np.column_stack([tilt, np.zeros(n), -np.ones(n)])
    s[:, 3:] /= np.linalg.norm(s[:, 3:], axis=1, keepdims=True)
    return s


def test_samples_follow_the_path_at_constant_speed():
    params = SprayParams()
    s = line_stroke(-300, 300, 0, 7)
    g = gun_samples(Program.from_strokes([s]), params)
    assert g.dt_s.sum() == pytest.approx(600 / params.gun_speed_mm_s)
    assert len(g) == math.ceil(600 / params.step_mm)
    np.testing.assert_allclose(np.diff(g.points[:, 0]), params.step_mm)
    np.testing.assert_allclose(np.linalg.norm(g.directions, axis=1), 1)


def test_single_pose_and_zero_length_strokes_are_held_for_the_dwell_time():
    params = SprayParams(dwell_s=0.25)
    still = np.repeat(line_stroke(0, 0, 0, 1), 3, axis=0)
    g = gun_samples(Program.from_strokes([line_stroke(5, 5, 5, 1), still]), params)
    assert len(g) == 2
    np.testing.assert_allclose(g.dt_s, 0.25)


def test_bad_poses_are_input_errors():
    bad = line_stroke(0, 10, 0, 2)
    bad[0, 3:] = 0
    with pytest.raises(InputError):
        gun_samples(Program.from_strokes([bad]), SprayParams())
    bad[0, 3:] = np.nan
    with pytest.raises(InputError):
        gun_samples(Program.from_strokes([bad]), SprayParams())


def test_resampling_a_path_ten_times_coarser_changes_the_film_by_under_2_percent():
    params = SprayParams(max_edge_mm=1e6)
    surf = prepare_surface(plate(700, 10), params)
    fine = _arc_stroke(1001)  # ~1 mm apart
    coarse = fine[::10]
    f_fine = simulate_thickness(surf, Program.from_strokes([fine]), params)
    f_coarse = simulate_thickness(surf, Program.from_strokes([coarse]), params)
    assert f_fine.max() > 10
    assert np.abs(f_coarse - f_fine).max() / f_fine.max() < 0.02
    # a straight pass does not depend on its sampling at all
    a = simulate_thickness(surf, Program.from_strokes([line_stroke(-400, 400, 0, 801)]), params)
    b = simulate_thickness(surf, Program.from_strokes([line_stroke(-400, 400, 0, 3)]), params)
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9)


def test_single_pass_peak_matches_the_documented_flux_scale():
    params = SprayParams(max_edge_mm=1e6)
    surf = prepare_surface(plate(300, 5, half_y_mm=120), params)
    film = simulate_thickness(surf, Program.from_strokes([line_stroke(-450, 450, 0, 10)]), params)
    # peak_rate · (4R/3) / v = 60 · 133.3 / 400 = 20 µm on the pass's centre line
    centre = (np.abs(surf.vertices[:, 1]) < 1e-9) & (np.abs(surf.vertices[:, 0]) < 200)
    np.testing.assert_allclose(film[centre], 20.0, rtol=5e-3)  # midpoint-rule ripple


def test_predicted_segments_run_as_their_own_strokes():
    params = SprayParams(max_edge_mm=1e6)
    surf = prepare_surface(plate(700, 10), params)
    stroke = _arc_stroke(400)  # 133 segments of 4 poses cover all 400
    segs = make_segments(stroke, np.zeros(len(stroke), np.int64), 4, 1).segments
    prog = segments_program(segs[np.random.default_rng(0).permutation(len(segs))])
    assert prog.num_strokes == len(segs)
    whole = simulate_thickness(surf, Program.from_strokes([stroke]), params)
    pieces = simulate_thickness(surf, prog, params)
    # consecutive segments share one pose, so together they cover the stroke exactly once
    assert np.abs(pieces - whole).max() / whole.max() < 0.02
