"""plan.json ``style``: PCD to the sketch by the issue's rule, spray time and strokes by origin."""

from __future__ import annotations

import numpy as np
import pytest

from paintnet.errors import InputError
from paintnet.plan.style import program_pcd, sketch_time_share, style_figures
from paintnet.program import Program, Timing


def _random_program(rng, n_strokes: int, poses_per_stroke: tuple[int, int]) -> Program:
    strokes = []
    for _ in range(n_strokes):
        n = int(rng.integers(*poses_per_stroke))
        d = rng.normal(size=(n, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        strokes.append(np.concatenate([rng.uniform(-300, 300, (n, 3)), d], axis=1))
    return Program.from_strokes(strokes)


def _slow_pcd(a: Program, b: Program, vertices: np.ndarray, num_poses: int) -> float:
    """The rule written out: index resampling, vertex-mean centre, max vertex distance, 0.25."""
    c = vertices.mean(axis=0)
    scale = max(float(np.sqrt(((v - c) ** 2).sum())) for v in vertices)

    def prep(p: Program) -> list[np.ndarray]:
        out = []
        for i in range(num_poses):
            k = round(i * (p.num_poses - 1) / (num_poses - 1))
            q = p.poses[k]
            out.append(np.concatenate([(q[:3] - c) / scale, 0.25 * q[3:]]))
        return out

    pa, pb = prep(a), prep(b)

    def directed(x: list[np.ndarray], y: list[np.ndarray]) -> float:
        return sum(min(float(((u - w) ** 2).sum()) for w in y) for u in x) / len(x)

    return 1e4 * (directed(pa, pb) + directed(pb, pa))


@pytest.mark.parametrize("num_poses", [5, 40])
def test_program_pcd_equals_the_obvious_double_loop(rng, num_poses):
    vertices = rng.uniform(-400, 400, (30, 3)) + [1000.0, -50.0, 7.0]
    for _ in range(3):
        a = _random_program(rng, 3, (2, 9))
        b = _random_program(rng, 2, (5, 30))
        assert program_pcd(a, b, vertices, num_poses) == pytest.approx(
            _slow_pcd(a, b, vertices, num_poses), rel=1e-9
        )


def test_program_pcd_self_zero_symmetric_and_normalised(rng):
    vertices = rng.uniform(-400, 400, (50, 3))
    a, b = _random_program(rng, 4, (20, 60)), _random_program(rng, 3, (20, 60))
    assert program_pcd(a, a, vertices) == 0.0
    ab = program_pcd(a, b, vertices)
    assert ab > 0 and program_pcd(b, a, vertices) == pytest.approx(ab, rel=1e-12)

    def moved(p: Program, s: float, t: np.ndarray) -> Program:
        return p.with_poses(np.concatenate([p.poses[:, :3] * s + t, p.poses[:, 3:]], axis=1))

    t = np.array([2500.0, -700.0, 90.0])
    for s in (0.001, 3.0):  # metres, or a bigger part: the same figure
        assert program_pcd(moved(a, s, t), moved(b, s, t), vertices * s + t) == pytest.approx(
            ab, rel=1e-9
        )


def test_program_pcd_of_an_empty_program_is_an_input_error(rng):
    a = _random_program(rng, 1, (3, 4))
    v = rng.normal(size=(8, 3))
    for x, y in ((Program.empty(), a), (a, Program.empty())):
        with pytest.raises(InputError, match="empty program"):
            program_pcd(x, y, v)


def test_time_share_and_strokes_by_origin_by_hand():
    # stroke 0: 3 poses 10 mm apart at 10 mm/s (2 s); stroke 1: 2 poses 30 mm apart at 10 mm/s
    # (3 s). Poses 0, 2 and 3 from the sketch: intervals 0 (1 s) and 3 (3 s) count, interval 2
    # crosses strokes (0 s), interval 1 starts at pose 1: 4 of 5 s.
    xyz = np.array([[0, 0, 0], [10, 0, 0], [20, 0, 0], [0, 50, 0], [30, 50, 0]], float)
    poses = np.concatenate([xyz, np.tile([0.0, 0.0, -1.0], (5, 1))], axis=1)
    prog = Program(poses, np.array([0, 0, 0, 1, 1]), np.array([0, 1]))
    timing = Timing.per_stroke_speed([10.0, 10.0])
    origin = np.array([True, False, True, True, False])
    assert sketch_time_share(prog, timing, origin) == pytest.approx(0.8)
    fig = style_figures(prog, timing, prog, origin, xyz, num_poses=10)
    assert fig["sketch_time_share"] == pytest.approx(0.8)
    assert fig["pcd_to_sketch"] == 0.0 and fig["pcd_num_poses"] == 10
    # both strokes mix sketch and added poses
    assert fig["strokes"] == {"total": 2, "sketch": 0, "sketch_and_added": 2, "added": 0}
    pure = style_figures(prog, timing, prog, np.array([True] * 3 + [False] * 2), xyz, 10)
    assert pure["strokes"] == {"total": 2, "sketch": 1, "sketch_and_added": 0, "added": 1}
    assert "by index" in fig["pcd_rule"]
    assert style_figures(prog, timing, Program.empty(), origin, xyz)["pcd_to_sketch"] is None
    with pytest.raises(ValueError, match="pose origins"):
        style_figures(prog, timing, prog, origin[:4], xyz)


def test_plan_json_style_of_a_plan_made_from_its_own_sketch(tmp_path):
    """Completion off: every final pose is the sketch's, so all of the time is on it and the
    plan stays close to it (refine re-spaces the poses: at L = 1000 index samples even a
    reordering of the same strokes scores several PCD units, hence the loose bound)."""
    import json

    from paintnet.optional import available
    from paintnet.plan.pipeline import PlanConfig, plan_part
    from paintnet.plan.report import write_plan
    from paintnet.sim import SprayParams
    from paintnet.synth import generate_sample

    mesh, expert, _ = generate_sample("cuboids", 0, 0)
    cfg, params = PlanConfig(baseline=False, do_complete=False), SprayParams()
    res = plan_part(mesh, sketch=expert, cfg=cfg, params=params, progress=lambda m: None)
    out = tmp_path / "out"
    write_plan(out, res, cfg, params, {"mesh": "part"}, mesh=mesh)
    style = json.loads((out / "plan.json").read_text())["style"]
    assert 0.9 <= style["sketch_time_share"] <= 1.0
    assert 0.0 <= style["pcd_to_sketch"] < 15.0
    assert style["strokes"]["total"] == res.program.num_strokes
    assert sum(style["strokes"][k] for k in ("sketch", "sketch_and_added", "added")) == (
        res.program.num_strokes
    )
    assert (
        style["strokes"]["added"] == 0 == res.info["strokes"]["added_passes"]
        and style["pcd_num_poses"] == 1000
    )
    if available("matplotlib"):
        page = (out / "report.html").read_text()
        assert "spray time on sketch strokes (%)" in page and "PCD to the sketch" in page
