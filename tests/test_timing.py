"""Timing: interval durations, pose times, spray/air/cycle time, sidecar round trips."""

from __future__ import annotations

import json

import numpy as np
import pytest

from paintnet.errors import InputError
from paintnet.program import Program, Timing, read_timing


def _program() -> Program:
    a = np.array([[0, 0, 0, 0, 0, -1], [30, 0, 0, 0, 0, -1], [30, 40, 0, 0, 0, -1.0]])
    b = np.array([[100, 0, 0, 0, 0, -1], [100, 0, 0, 1, 0, 0], [160, 0, 0, 1, 0, 0.0]])
    return Program.from_strokes([a, b], stroke_ids=[3, 7])


def _slow_pose_times(program: Program, timing: Timing, standoff_mm: float = 120.0) -> list[float]:
    """Pose times written out pose by pose, the obvious way."""
    t, out = 0.0, []
    for i in range(program.num_poses):
        if i:
            prev, cur = program.poses[i - 1], program.poses[i]
            if program.stroke_index[i] == program.stroke_index[i - 1]:
                step = float(np.linalg.norm(cur[:3] - prev[:3]))
                if timing.rule == "per-pose":
                    t += timing.seconds_per_pose
                elif timing.rule == "constant-speed":
                    t += step / timing.gun_speed_mm_s
                elif timing.rule == "per-pose-speed":
                    t += step / timing.pose_speeds_mm_s[i - 1]
                else:
                    t += step / timing.stroke_speeds_mm_s[program.stroke_index[i]]
            else:
                air = (cur[:3] - standoff_mm * cur[3:]) - (prev[:3] - standoff_mm * prev[3:])
                t += float(np.linalg.norm(air)) / timing.air_speed_mm_s
        out.append(t)
    return out


@pytest.mark.parametrize(
    "timing",
    [
        Timing.constant_speed(250.0),
        Timing.per_pose(0.05),
        Timing.per_stroke_speed([100, 400]),
        Timing.per_pose_speed([100, 200, 200, 300, 50, 50]),
    ],
)
def test_pose_times_match_a_pose_by_pose_sum(timing):
    prog = _program()
    np.testing.assert_allclose(timing.pose_times_s(prog), _slow_pose_times(prog, timing))
    t = timing.pose_times_s(prog)
    assert np.all(np.diff(t) >= 0)
    spray = timing.interval_durations_s(prog).sum()
    assert timing.spray_time_s(prog) == pytest.approx(spray)
    assert timing.cycle_time_s(prog) == pytest.approx(t[-1])  # spray + air, nothing else


def test_per_pose_time_does_not_depend_on_spacing_and_constant_speed_does():
    prog = _program()
    assert Timing.per_pose(0.1).spray_time_s(prog) == pytest.approx(4 * 0.1)
    assert Timing.constant_speed(10.0).spray_time_s(prog) == pytest.approx((30 + 40 + 60) / 10)
    # the air move goes nozzle to nozzle: (30, 40, 120) -> (100, 0, 120)
    assert Timing.per_pose(0.1).air_moves_mm(prog) == pytest.approx([np.hypot(70, 40)])


def test_round_trip_keeps_only_the_rules_value():
    for t in (
        Timing.constant_speed(321.0, 900.0),
        Timing.per_pose(0.0125),
        Timing.per_stroke_speed([1, 2]),
        Timing.per_pose_speed([1, 2, 3]),
    ):
        d = json.loads(json.dumps(t.to_dict()))
        assert Timing.from_dict(d) == t
    t = Timing("per-pose", seconds_per_pose=0.02)  # the default gun speed is not kept
    assert t.gun_speed_mm_s is None and t.describe() == {
        "timing": "per-pose",
        "seconds_per_pose": 0.02,
    }
    assert Timing.constant_speed(400).describe() == {
        "timing": "constant-speed",
        "gun_speed_mm_s": 400,
    }


@pytest.mark.parametrize(
    "bad",
    [{"rule": "fast"}, {"rule": "per-pose"}, {"rule": "per-pose", "seconds_per_pose": -1},
     {"rule": "constant-speed", "gun_speed": 3}, [1, 2], {"rule": "per-pose", "seconds_per_pose": "x"}],
)  # fmt: skip
def test_bad_timings_are_input_errors(bad):
    with pytest.raises(InputError):
        Timing.from_dict(bad)


def test_per_stroke_speed_needs_one_speed_per_stroke():
    with pytest.raises(ValueError, match="stroke speeds"):
        Timing.per_stroke_speed([1.0]).interval_durations_s(_program())


def test_read_timing_from_a_sidecar(tmp_path):
    f = tmp_path / "prediction.json"
    f.write_text(json.dumps({"name": "x", "timing": Timing.per_pose(0.01).to_dict()}))
    assert read_timing(f) == Timing.per_pose(0.01)
    f.write_text(json.dumps({"name": "x"}))
    with pytest.raises(InputError, match='prediction.json: no "timing" key'):
        read_timing(f)
    f.write_text(json.dumps({"timing": {"rule": "per-pose"}}))
    with pytest.raises(InputError, match="prediction.json"):
        read_timing(f)
    with pytest.raises(InputError, match="cannot read"):
        read_timing(tmp_path / "missing.json")


def test_summary_states_rule_value_and_times():
    prog = _program()
    s = Timing.per_pose(0.1).summary(prog)
    assert s["timing"] == "per-pose" and s["seconds_per_pose"] == 0.1
    assert s["spray_time_s"] == pytest.approx(0.4)
    assert s["cycle_time_s"] == pytest.approx(0.4 + np.hypot(70, 40) / 1000.0)


def test_carry_timing_keeps_per_pose_unless_a_stroke_is_resampled():
    from paintnet.postprocess.modifiers import order_strokes, resample_strokes
    from paintnet.program import carry_timing

    prog = _program()
    t = Timing.per_pose(0.1, air_speed_mm_s=500.0)

    assert carry_timing(prog, order_strokes(prog), t) == t
    dense = resample_strokes(prog, spacing_mm=5.0)
    moved = carry_timing(prog, dense, t)
    assert moved.rule == "per-stroke-speed" and moved.air_speed_mm_s == 500.0
    # each stroke keeps its duration: 70 mm in 0.2 s, 60 mm (plus a swing) in 0.2 s
    np.testing.assert_allclose(moved.stroke_speeds_mm_s, [70 / 0.2, 60 / 0.2])
    dur = moved.interval_durations_s(dense)
    for k in range(2):  # resampling keeps each stroke's length, so its duration is kept too
        assert dur[dense.stroke_index[1:] == k].sum() == pytest.approx(0.2)
    c = Timing.constant_speed(300.0)
    assert carry_timing(prog, dense, c) == c


def test_per_pose_speed_needs_one_speed_per_pose_and_views_per_stroke():
    prog = _program()
    with pytest.raises(InputError, match="6 poses"):
        Timing.per_pose_speed([1.0] * 5).interval_durations_s(prog)
    t = Timing.per_pose_speed([10, 20, 20, 30, 30, 60])
    view = t.per_stroke_view(prog)  # each stroke's spray time kept, as its mean speed
    assert view.rule == "per-stroke-speed"
    assert view.spray_time_s(prog) == pytest.approx(t.spray_time_s(prog))
    np.testing.assert_allclose(view.stroke_speeds_mm_s, [70 / (30 / 10 + 40 / 20), 30.0])
    assert Timing.per_pose(0.1).per_stroke_view(prog) == Timing.per_pose(0.1)
