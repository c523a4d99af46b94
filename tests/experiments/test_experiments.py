"""Smoke test of every study at the ``tiny`` budget on a tiny generated four-category data set,
plus unit checks of the pieces (budgets, run keys, subsets, views, tables)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh

from paintnet.data.segments import k_star
from paintnet.experiments import STUDIES
from paintnet.experiments.budget import BUDGETS, Budget, get_budget
from paintnet.experiments.data import make_view, resolve_categories, subset_names
from paintnet.experiments.results import markdown_table, pivot
from paintnet.experiments.runs import RunSpec, pred_poses_for
from paintnet.io.layout import read_split
from paintnet.io.trajectory import write_trajectory
from paintnet.program import Program

CATS = ("cuboids", "windows", "shelves", "containers")


def _box_program(ext: np.ndarray, passes: int = 3, per_pass: int = 12) -> Program:
    """Two raster strokes (top and front faces) on a box centred at the origin."""
    ex, ey, ez = ext
    strokes = []
    for face in ("top", "front"):
        rows = []
        span = ey if face == "top" else ez
        for k, v in enumerate(np.linspace(-0.3 * span, 0.3 * span, passes)):
            xs = np.linspace(-0.4 * ex, 0.4 * ex, per_pass)[:: (-1 if k % 2 else 1)]
            if face == "top":
                p = np.stack([xs, np.full_like(xs, v), np.full_like(xs, ez / 2)], 1)
                d = [0.0, 0.0, -1.0]
            else:
                p = np.stack([xs, np.full_like(xs, ey / 2), np.full_like(xs, v)], 1)
                d = [0.0, -1.0, 0.0]
            rows.append(np.concatenate([p, np.tile(d, (len(xs), 1))], 1))
        strokes.append(np.concatenate(rows))
    return Program.from_strokes(strokes)


def write_tiny_dataset(root: Path, n_train: int = 4, n_test: int = 2) -> Path:
    rng = np.random.default_rng(0)
    for cat in CATS:
        names = []
        for i in range(n_train + n_test):
            ext = rng.uniform(250, 400, size=3)
            name = f"{cat}_{i:02d}"
            d = root / cat / name
            d.mkdir(parents=True)
            trimesh.creation.box(extents=ext).export(d / f"{name}.obj")
            write_trajectory(d / "trajectory.txt", _box_program(ext))
            names.append(name)
        (root / cat / "train_split.json").write_text(json.dumps(names[:n_train]))
        (root / cat / "test_split.json").write_text(json.dumps(names[n_train:]))
    return root


@pytest.fixture(scope="module")
def tiny_experiment(tmp_path_factory):
    from paintnet.experiments.session import open_experiment, run_studies

    base = tmp_path_factory.mktemp("exp")
    data = write_tiny_dataset(base / "data")
    exp = open_experiment(base / "out", get_budget("tiny"), data)
    results = run_studies(exp, ["all"])
    return exp, results


def test_every_study_runs_and_writes_results(tiny_experiment):
    exp, results = tiny_experiment
    assert set(results) == set(STUDIES)
    for name in STUDIES:
        doc = json.loads((exp.out_dir / name / "results.json").read_text())
        assert doc["study"] == name and doc["budget"]["name"] == "tiny"
        assert (exp.out_dir / name / "results.md").read_text().startswith("## ")
    for name in STUDIES:
        timing = json.loads((exp.out_dir / name / "timing.json").read_text())
        assert timing["wall_s"] > 0 and timing["invocations"] == 1
    summary = (exp.out_dir / "RESULTS.md").read_text()
    assert all(f"| {name} |" in summary for name in STUDIES)


def test_segments_table_covers_methods_and_categories(tiny_experiment):
    exp, results = tiny_experiment
    rows = results["segments"]["rows"]
    methods = {(r["method"], r["category"]) for r in rows}
    for cat in CATS:
        for m in ("pointwise", "lambda10", "lambda4", "raster"):
            assert (m, cat) in methods
    assert ("multipath", "cuboids") in methods and ("multipath", "windows") not in methods
    assert (exp.out_dir / "segments" / "poses_cuboids.png").is_file()
    for r in rows:
        assert 0.0 <= r["pc_percent"] <= 100.0
        if r["method"] != "raster":
            assert np.isfinite(r["pcd"]) and r["pcd"] > 0
            assert r["paper_pcd"] is not None


def test_runs_are_shared_and_skipped_when_rerun(tiny_experiment):
    from paintnet.experiments.session import run_studies

    exp, _ = tiny_experiment
    runs_before = sorted(p.name for p in exp.runs_dir.iterdir())
    # λ=4 cuboids is trained once for Table III and reused by the concatenation study.
    lam4 = exp.spec("cuboids", lambda_points=4, overlap=1, attraction=True)
    assert (exp.run_dir(lam4) / "done.json").is_file()
    mtime = (exp.run_dir(lam4) / "done.json").stat().st_mtime
    run_studies(exp, ["segments", "concatenation"])
    assert sorted(p.name for p in exp.runs_dir.iterdir()) == runs_before
    assert (exp.run_dir(lam4) / "done.json").stat().st_mtime == mtime


def test_concatenation_counts_strokes(tiny_experiment):
    _, results = tiny_experiment
    for r in results["concatenation"]["rows"]:
        assert 1 <= r["strokes_after"] <= r["segments"]
        assert r["expert_strokes"] == 2


def test_lambda_study_fixes_the_predicted_pose_count(tiny_experiment):
    exp, results = tiny_experiment
    poses = exp.budget.traj_points_for("cuboids")
    for r in results["lambda"]["rows"]:
        assert abs(r["predicted_poses"] - poses) <= r["lambda"] / 2


def test_few_shot_fine_tunes_from_the_pretrained_run(tiny_experiment):
    exp, results = tiny_experiment
    rows = results["few-shot"]["rows"]
    assert {r["method"] for r in rows} == {"scratch", "fine-tuned"}
    ft = next(r for r in rows if r["method"] == "fine-tuned")
    cfg = json.loads((exp.runs_dir / ft["run"] / "config.json").read_text())
    assert cfg["init_from"] and "cuboids+windows+shelves" in cfg["init_from"]


def test_summary_copies_plots_next_to_the_document(tiny_experiment, tmp_path):
    from paintnet.experiments.session import write_summary

    exp, _ = tiny_experiment
    doc = write_summary(exp, tmp_path / "docs" / "RESULTS.md", tmp_path / "docs" / "images")
    text = doc.read_text()
    assert "](images/results_lambda_lambda_pcd.png)" in text
    assert (tmp_path / "docs" / "images" / "results_lambda_lambda_pcd.png").is_file()


def test_studies_that_lack_a_category_are_skipped_not_fatal(tmp_path):
    from paintnet.errors import InputError
    from paintnet.experiments.session import open_experiment, run_studies

    data = write_tiny_dataset(tmp_path / "data", n_train=3, n_test=1)
    exp = open_experiment(tmp_path / "out", get_budget("tiny"), data, ["windows"])
    results = run_studies(exp, ["joint", "lambda"])  # need containers / cuboids
    assert "containers" in results["joint"]["skipped"]
    assert "cuboids" in results["lambda"]["skipped"]
    assert not exp.runs_dir.exists()
    with pytest.raises(InputError):
        run_studies(exp, ["joint"])


def test_budgets_validate_and_round_trip():
    for b in BUDGETS.values():
        assert Budget.from_dict(json.loads(json.dumps(b.to_dict()))) == b
    assert get_budget("cpu", epochs=3).epochs == 3
    assert BUDGETS["paper"].epochs == 1200 and BUDGETS["paper"].repetitions == 12
    assert BUDGETS["paper"].short_epochs() == 120
    with pytest.raises(Exception, match="unknown budget"):
        get_budget("huge")


def test_run_keys_depend_on_identity_only():
    a = RunSpec(categories=("cuboids",), traj_points=600, epochs=5)
    assert a.key() == RunSpec(categories=("cuboids",), traj_points=600, epochs=5).key()
    assert a.key() != a.with_(overlap=0).key()
    ft = a.with_(categories=("containers",), init_from=a)
    assert ft.key() != a.with_(categories=("containers",)).key()


@pytest.mark.parametrize("lam,ov,k", [(4, 1, 150), (4, 0, 150), (1, 0, 600), (10, 2, 60)])
def test_pred_poses_gives_the_wanted_segment_count(lam, ov, k):
    spec = RunSpec(categories=("cuboids",), lambda_points=lam, overlap=ov, num_segments=k)
    assert k_star(pred_poses_for(spec), lam, ov) == k


def test_subsets_are_seeded_and_nested_in_the_split():
    names = [f"p{i}" for i in range(20)]
    a = subset_names(names, 0.25, seed=1)
    assert a == subset_names(names, 0.25, seed=1) and len(a) == 5
    assert set(a) <= set(names) and a == [n for n in names if n in a]
    assert a != subset_names(names, 0.25, seed=2)
    assert len(subset_names(names, 0.05, seed=0)) == 3  # never fewer than 3 (train + val)


def test_view_links_samples_without_touching_the_source(tmp_path):
    src = write_tiny_dataset(tmp_path / "src", n_train=3, n_test=1)
    before = sorted(str(p) for p in src.rglob("*"))
    view = make_view(tmp_path / "view", src, {"cuboids": {"train": ["cuboids_01"], "test": []}})
    assert read_split(view, "cuboids", "train") == ["cuboids_01"]
    assert (view / "cuboids" / "cuboids_01").resolve() == (src / "cuboids" / "cuboids_01").resolve()
    assert sorted(str(p) for p in src.rglob("*")) == before
    assert resolve_categories(src) == {c: c for c in CATS}


def test_markdown_table_and_pivot():
    rows = [
        {"m": "a", "c": "x", "v": 1.0},
        {"m": "a", "c": "y", "v": None},
        {"m": "b", "c": "x", "v": 2.5e6},
    ]
    table, cols = pivot(rows, "m", "c", "v")
    assert cols == ["x", "y"]
    md = markdown_table(table, ["m", *cols])
    assert md.splitlines()[2] == "| a | 1.00 | — |"
    assert "2.5e+06" in md
