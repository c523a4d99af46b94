"""``paintnet evaluate --join``: PC of the joined program equals the documented CLI path,
``predict --join`` + ``simulate --timing-from prediction.json --reference <expert>
--reference-timing per-pose`` (and at constant speed), on the same part; bad flag combinations
are one-line errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from paintnet.cli import main
from paintnet.io.layout import read_split
from paintnet.io.trajectory import read_trajectory


def _train(box_root, out, *extra):
    argv = ["-q", "train", "--data", str(box_root), "--category", "boxes", "--preset", "tiny"]
    argv += ["--epochs", "1", "--precision", "fp32", "--no-progress", *extra, "--out", str(out)]
    assert main(argv) == 0
    return out


@pytest.fixture(scope="module")
def runs(box_root, tmp_path_factory):
    base = tmp_path_factory.mktemp("evaljoin")
    return {
        "segments": _train(box_root, base / "segments"),
        "masks": _train(box_root, base / "masks", "--kind", "masks"),
    }


def _first_test_part(box_root):
    name = read_split(box_root, "boxes", "test")[0]
    d = box_root / "boxes" / name
    return name, d / f"{name}.obj", d / "trajectory.txt"


def _evaluate(run, box_root, out, *extra):
    argv = ["-q", "evaluate", "--checkpoint", str(run), "--data", str(box_root)]
    argv += ["--max-parts", "1", "--precision", "fp32", *extra, "--out", str(out)]
    return main(argv)


def _simulate(mesh, pred, expert, out, *timing):
    argv = ["-q", "simulate", "--mesh", str(mesh), "--no-png", "--out", str(out)]
    argv += ["--trajectory", str(pred / "trajectory_joined.txt"), "--reference", str(expert)]
    assert main([*argv, *timing]) == 0
    return json.loads((out / "report.json").read_text())["pc_percent"]


@pytest.mark.parametrize(
    ("kind", "join", "tau"), [("segments", "tau", "0.5"), ("masks", "masks", None)]
)
def test_evaluate_join_equals_predict_join_then_simulate(runs, box_root, tmp_path, kind, join, tau):
    run = runs[kind]
    tau_args = ["--tau", tau] if tau else []
    assert _evaluate(run, box_root, tmp_path / "eval", "--join", join, *tau_args) == 0
    m = json.loads((tmp_path / "eval" / "metrics.json").read_text())
    name, mesh, expert = _first_test_part(box_root)
    part = m["parts"][0]
    assert part["name"] == name
    how = {"method": "tau", "tau": 0.5} if join == "tau" else {"method": "masks"}
    assert m["join"] == {**how, "pace": "area"}  # predict --join's default for a mesh

    pred = tmp_path / "pred"
    argv = ["-q", "predict", "--checkpoint", str(run), "--mesh", str(mesh), "--precision", "fp32"]
    assert main([*argv, "--join", join, *tau_args, "--out", str(pred)]) == 0
    joined = read_trajectory(pred / "trajectory_joined.txt")
    info = json.loads((pred / "prediction.json").read_text())
    assert part["strokes"] == joined.num_strokes == info["joined"]["strokes"]
    assert info["joined"]["pace"] == "area"
    if join == "tau":  # the threshold joins segments here, so scoring them unjoined would differ
        assert joined.num_strokes < info["k_star"]

    per_pose = _simulate(
        mesh,
        pred,
        expert,
        tmp_path / "sim_pose",
        "--timing-from",
        str(pred / "prediction.json"),
        "--reference-timing",
        "per-pose",
    )
    constant = _simulate(mesh, pred, expert, tmp_path / "sim_const", "--timing", "constant-speed")
    assert part["pc_percent"] == pytest.approx(per_pose, abs=1e-6)
    assert part["pc_constant_speed_percent"] == pytest.approx(constant, abs=1e-6)
    timing = info["timing"]
    assert part["seconds_per_pose"] == pytest.approx(timing["seconds_per_pose"], rel=1e-12)
    assert "joined by" in (tmp_path / "eval" / "metrics.md").read_text()


def test_evaluate_without_join_scores_each_segment_as_a_stroke(runs, box_root, tmp_path):
    assert _evaluate(runs["segments"], box_root, tmp_path / "eval") == 0
    m = json.loads((tmp_path / "eval" / "metrics.json").read_text())
    assert m["join"] is None and "strokes" not in m["parts"][0]
    assert "each segment its own stroke" in (tmp_path / "eval" / "metrics.md").read_text()


def test_pace_none_scores_the_networks_spacing(runs, box_root, tmp_path):
    """``--pace none`` is the unpaced joined program: the one ``predict --join --pace none``
    writes (same strokes, the network's poses), and pacing changes the poses, not the count."""
    name, mesh, expert = _first_test_part(box_root)
    run = runs["segments"]
    assert _evaluate(run, box_root, tmp_path / "eval", "--join", "tau", "--pace", "none") == 0
    m = json.loads((tmp_path / "eval" / "metrics.json").read_text())
    assert (
        m["join"]["pace"] == "none"
        and "paced" not in (tmp_path / "eval" / "metrics.md").read_text()
    )
    argv = ["-q", "predict", "--checkpoint", str(run), "--mesh", str(mesh), "--precision", "fp32"]
    assert main([*argv, "--join", "tau", "--pace", "none", "--out", str(tmp_path / "raw")]) == 0
    assert main([*argv, "--join", "tau", "--out", str(tmp_path / "paced")]) == 0
    raw = read_trajectory(tmp_path / "raw" / "trajectory_joined.txt")
    paced = read_trajectory(tmp_path / "paced" / "trajectory_joined.txt")
    assert (
        json.loads((tmp_path / "raw" / "prediction.json").read_text())["joined"]["pace"] == "none"
    )
    assert raw.num_strokes == paced.num_strokes and len(raw.poses) == len(paced.poses)
    assert not np.allclose(raw.poses, paced.poses)
    per_pose = _simulate(
        mesh, tmp_path / "raw", expert, tmp_path / "sim", "--timing-from",
        str(tmp_path / "raw" / "prediction.json"), "--reference-timing", "per-pose",
    )  # fmt: skip
    assert m["parts"][0]["pc_percent"] == pytest.approx(per_pose, abs=1e-6)


@pytest.mark.parametrize(
    ("kind", "flags", "words"),
    [
        ("segments", ["--tau", "0.2"], "--tau"),
        ("masks", ["--join", "masks", "--tau", "0.2"], "--tau"),
        ("segments", ["--join", "tau", "--no-coverage"], "--no-coverage"),
        ("segments", ["--join", "masks"], "--kind masks"),
        ("segments", ["--pace", "none"], "--join"),
    ],
)
def test_bad_join_flags_are_one_line_errors(runs, box_root, tmp_path, capsys, kind, flags, words):
    capsys.readouterr()
    assert _evaluate(runs[kind], box_root, tmp_path / "eval", *flags) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err
    assert not (tmp_path / "eval" / "metrics.json").exists()


@pytest.mark.parametrize(
    ("flags", "words"),
    [(["--pace", "area"], "--join"), (["--join", "tau", "--pace", "area", "--points"], "--mesh")],
)
def test_bad_predict_pace_flags_are_one_line_errors(runs, box_root, tmp_path, capsys, flags, words):
    """Pacing needs a joined program and a surface: a point cloud has none to pace on."""
    _, mesh, _ = _first_test_part(box_root)
    cloud = tmp_path / "cloud.npy"
    np.save(cloud, np.random.default_rng(0).uniform(-300, 300, (500, 3)))
    src = ["--points", str(cloud)] if "--points" in flags else ["--mesh", str(mesh)]
    flags = [f for f in flags if f != "--points"]
    argv = ["-q", "predict", "--checkpoint", str(runs["segments"]), *src, *flags]
    capsys.readouterr()
    assert main([*argv, "--out", str(tmp_path / "pred")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err
    assert not (tmp_path / "pred").exists()
