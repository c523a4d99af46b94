"""A generated dataset knows its pose interval: ``paintnet generate --dt-s`` writes it to the
root's ``paintnet_generate.json``, the dataset reads it into ``sample_dt_s`` (an explicit value
wins), and a run stores the value used. Real PaintNet roots have no record: 4 ms."""

from __future__ import annotations

import json
import logging
import shutil
from dataclasses import replace

import numpy as np
import pytest

from paintnet.cli import main
from paintnet.conventions import SAMPLE_DT_S
from paintnet.data.dataset import PaintNetDataset, PreprocessConfig
from paintnet.data.spray_time import item_spray_time_s
from paintnet.errors import InputError
from paintnet.io.generated import (
    GENERATE_RECORD,
    add_generated_category,
    read_generate_record,
    recorded_sample_dt_s,
)
from paintnet.io.inspect import inspect_path
from paintnet.io.layout import list_samples
from paintnet.io.trajectory import read_trajectory
from paintnet.synth import generate_dataset
from paintnet.train.config import TrainConfig, build_config
from paintnet.train.loop import train
from tests.helpers.tiny_dataset import write_box_dataset

CFG = PreprocessConfig(pc_points=64, n_dense=256, traj_points=50)


@pytest.fixture(scope="module")
def roots(tmp_path_factory):
    """The same two cuboids generated at 16 ms (by the CLI) and at 4 ms (by the library)."""
    base = tmp_path_factory.mktemp("dt")
    r16, r4 = base / "r16", base / "r4"
    args = ["generate", "--category", "cuboids", "--num-samples", "2", "--seed", "1"]
    assert main([*args, "--dt-s", "0.016", "--out", str(r16)]) == 0
    generate_dataset(r4, "cuboids", 2, seed=1)
    return r16, r4


def tree_bytes(folder):
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def slow_seconds_per_pose(trajectory, item, dt_s: float) -> float:
    """dt_s per recorded in-stroke interval over the item's resampled in-stroke intervals."""
    si = read_trajectory(trajectory).stroke_index
    spray = sum(dt_s for i in range(1, len(si)) if si[i] == si[i - 1])
    ri = item["pose_stroke"]
    return spray / sum(1 for i in range(1, len(ri)) if ri[i] == ri[i - 1])


def bare_copy(root, dest):
    """``root`` without its generator record (as a real PaintNet root)."""
    shutil.copytree(root, dest, ignore=shutil.ignore_patterns(GENERATE_RECORD))
    return dest


def test_generate_records_its_interval(roots):
    r16, r4 = roots
    rec16, rec4 = read_generate_record(r16), read_generate_record(r4)
    assert rec16 is not None and rec4 is not None
    assert rec16.dt_s == 0.016 and rec4.dt_s == SAMPLE_DT_S
    assert {c: (e.samples, e.seed) for c, e in rec16.categories.items()} == {"cuboids": (2, 1)}
    on_disk = json.loads((r16 / GENERATE_RECORD).read_text())
    assert on_disk["dt_s"] == 0.016 and on_disk["generator"].startswith("paintnet ")
    # the interval took effect: the same strokes hold about 4x fewer poses
    n16 = sum(
        len(read_trajectory(s.trajectory).poses) for s in list_samples(r16, "cuboids", "train")
    )
    n4 = sum(len(read_trajectory(s.trajectory).poses) for s in list_samples(r4, "cuboids", "train"))
    assert 3.9 < n4 / n16 < 4.1
    rep = inspect_path(r16)  # paintnet inspect shows it
    assert rep["pose_interval_s"] == 0.016 and rep["pose_interval_from"] == GENERATE_RECORD


def test_items_time_follows_the_record(roots, tmp_path):
    r16, r4 = roots
    cache = tmp_path / "cache"  # shared: a cached 4 ms item must not answer a 16 ms one
    ds16 = PaintNetDataset(r16, "cuboids", "train", CFG, 800.0, cache_dir=cache)
    bare_root = bare_copy(r16, tmp_path / "bare")
    bare = PaintNetDataset(bare_root, "cuboids", "train", CFG, 800.0, cache_dir=cache)
    ds4 = PaintNetDataset(r4, "cuboids", "train", CFG, 800.0, cache_dir=cache)
    assert CFG.sample_dt_s is None  # resolved per dataset, the config itself is untouched
    assert ds16.cfg.sample_dt_s == 0.016
    assert bare.cfg.sample_dt_s == ds4.cfg.sample_dt_s == SAMPLE_DT_S
    assert len(ds16) == len(ds4) == 2
    for i in range(len(ds16)):
        a, b, c = ds16[i], bare[i], ds4[i]
        sp = ds16.samples[i]
        assert float(a["seconds_per_pose"]) == pytest.approx(
            slow_seconds_per_pose(sp.trajectory, a, 0.016), rel=1e-12
        )
        assert float(a["seconds_per_pose"]) == pytest.approx(4 * float(b["seconds_per_pose"]))
        # the physics: the 16 ms part sprays as long as the same part recorded every 4 ms
        # (each stroke's duration is rounded to its own interval); read as 4 ms, 4x too short
        t16, t_bare, t4 = (item_spray_time_s(x) for x in (a, b, c))
        assert t16 is not None and t_bare is not None and t4 is not None
        strokes = int(a["pose_stroke"].max()) + 1
        assert abs(t16 - t4) <= strokes * 0.016
        assert t_bare == pytest.approx(t16 / 4)
    assert len(list(cache.glob("*.npz"))) == 6


def test_explicit_interval_wins_and_a_mismatch_warns(roots, tmp_path, caplog):
    r16, _ = roots
    auto = PaintNetDataset(r16, "cuboids", "train", CFG, 800.0, cache_dir=tmp_path)
    given = replace(CFG, sample_dt_s=0.008)
    with caplog.at_level(logging.WARNING):
        ds = PaintNetDataset(r16, "cuboids", "train", given, 800.0, cache_dir=tmp_path)
    assert ds.cfg.sample_dt_s == 0.008
    assert GENERATE_RECORD in caplog.text and "0.016" in caplog.text
    assert float(ds[0]["seconds_per_pose"]) == pytest.approx(float(auto[0]["seconds_per_pose"]) / 2)
    caplog.clear()
    with caplog.at_level(logging.WARNING):  # agreeing with the record: no warning
        same = replace(CFG, sample_dt_s=0.016)
        PaintNetDataset(r16, "cuboids", "train", same, 800.0, cache_dir=tmp_path)
    assert not caplog.text


def test_conflicting_intervals_are_one_line_errors(roots, tmp_path):
    r16, _ = roots
    root = tmp_path / "root"
    shutil.copytree(r16, root)
    shutil.copytree(root / "cuboids", root / "more")
    add_generated_category(root, "more", 2, 1, 0.016)  # merged: both at 16 ms
    rec = read_generate_record(root)
    assert rec is not None and sorted(rec.categories) == ["cuboids", "more"]
    before = tree_bytes(root)
    with pytest.raises(InputError) as e:  # another interval next to a recorded category
        generate_dataset(root, "cuboids", 1, seed=0, dt_s=SAMPLE_DT_S, overwrite=True)
    assert str(e.value).startswith(str(root / GENERATE_RECORD)) and "\n" not in str(e.value)
    assert tree_bytes(root) == before  # refused before anything was written
    # a recorded 16 ms category and an unlisted one (PaintNet's 4 ms) cannot train together
    shutil.copytree(root / "cuboids", root / "cuboids-v1")
    with pytest.raises(InputError) as e:
        PaintNetDataset(root, ["cuboids", "cuboids-v1"], "train", CFG, 800.0, cache_dir=tmp_path)
    assert str(e.value).startswith(str(root / GENERATE_RECORD)) and "\n" not in str(e.value)
    assert "cuboids-v1" in str(e.value)
    assert recorded_sample_dt_s(root, ["cuboids", "more"]) == (0.016, root / GENERATE_RECORD)
    # a bad record is an error naming it
    (root / GENERATE_RECORD).write_text('{"format": 1, "dt_s": 0, "categories": {}}')
    with pytest.raises(InputError, match="dt_s must be a positive") as e:
        PaintNetDataset(root, "cuboids", "train", CFG, 800.0, cache_dir=tmp_path)
    assert str(e.value).startswith(str(root / GENERATE_RECORD))


def test_regenerating_the_only_recorded_category_may_change_the_interval(roots, tmp_path):
    r16, _ = roots
    root = tmp_path / "root"
    shutil.copytree(r16, root)
    shutil.copytree(root / "cuboids", root / "gone")
    add_generated_category(root, "gone", 2, 1, 0.016)
    shutil.rmtree(root / "gone")  # its entry no longer blocks the root
    generate_dataset(root, "cuboids", 1, seed=0, dt_s=SAMPLE_DT_S, overwrite=True)
    rec = read_generate_record(root)
    assert rec is not None and rec.dt_s == SAMPLE_DT_S
    assert {c: (e.samples, e.seed) for c, e in rec.categories.items()} == {"cuboids": (1, 0)}


def test_a_root_without_a_record_keeps_4_ms(tmp_path):
    root = write_box_dataset(tmp_path / "data", "boxes", n_train=2, n_test=1)
    assert recorded_sample_dt_s(root, ["boxes"]) is None
    assert inspect_path(root)["pose_interval_s"] == SAMPLE_DT_S
    ds = PaintNetDataset(root, "boxes", "train", CFG, 900.0, cache_dir=tmp_path / "c")
    assert ds.cfg.sample_dt_s == SAMPLE_DT_S
    it = ds[0]
    assert float(it["seconds_per_pose"]) == pytest.approx(
        slow_seconds_per_pose(ds.samples[0].trajectory, it, SAMPLE_DT_S), rel=1e-12
    )


def test_a_run_stores_the_recorded_interval(tmp_path):
    root = write_box_dataset(tmp_path / "data", "boxes", n_train=4, n_test=1)
    cfg = build_config("tiny", categories="boxes", epochs=1, traj_points=50, precision="fp32")
    bare = PaintNetDataset(root, "boxes", "train", cfg.data, 900.0, use_cache=False)
    add_generated_category(root, "boxes", 5, 0, 0.016)  # as if generated every 16 ms
    train(replace(cfg, num_threads=1, data_workers=1), root, tmp_path / "run")
    saved = TrainConfig.from_dict(json.loads((tmp_path / "run" / "config.json").read_text()))
    assert saved.data.sample_dt_s == 0.016
    four_ms = np.mean([float(bare[i]["seconds_per_pose"]) for i in range(len(bare))])
    assert saved.seconds_per_pose == pytest.approx(4 * four_ms)


def test_train_flag_sets_the_interval(capsys):
    assert main(["train", "--preset", "tiny", "--sample-dt-s", "0.008", "--print-config"]) == 0
    assert json.loads(capsys.readouterr().out)["data"]["sample_dt_s"] == 0.008
    assert main(["train", "--preset", "tiny", "--print-config"]) == 0
    assert json.loads(capsys.readouterr().out)["data"]["sample_dt_s"] is None
    assert main(["train", "--preset", "tiny", "--sample-dt-s", "0", "--print-config"]) == 2
    assert "--sample-dt-s" in capsys.readouterr().err


def test_simulate_runs_a_generated_reference_at_its_recorded_interval(roots, tmp_path):
    r16, _ = roots
    sp = list_samples(r16, "cuboids", "train")[0]
    out = tmp_path / "sim"
    args = ["simulate", "--mesh", str(sp.mesh), "--trajectory", str(sp.trajectory)]
    args += ["--reference", str(sp.trajectory), "--timing", "per-pose"]
    assert main([*args, "--seconds-per-pose", "0.016", "--out", str(out), "--no-png"]) == 0
    film, ref = np.load(out / "thickness.npy"), np.load(out / "reference_thickness.npy")
    assert film.max() > 0 and np.allclose(ref, film)  # the same program at the same interval
