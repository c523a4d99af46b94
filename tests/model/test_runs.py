"""The one model loader (:mod:`paintnet.model.runs`) and the checkpoint format under it.

A tiny untrained network saved as a run stands in for a trained one: loading only has to give
back the same network, and every bad source has to end in one line naming the file.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
import trimesh

from paintnet.cli import main
from paintnet.errors import InputError
from paintnet.model.build import build_model, compute_groups
from paintnet.model.checkpoint import FORMAT_VERSION, load_checkpoint, save_checkpoint
from paintnet.model.runs import load_run, normalization_for, open_checkpoint, resolve_source
from paintnet.train.config import TrainConfig, build_config


def _config() -> TrainConfig:
    return build_config("tiny", dataset_scale_mm=250.0, precision="fp32")


def _save_run(run: Path, cfg: TrainConfig, seed: int = 0) -> torch.nn.Module:
    model = build_model(cfg.model, seed=seed)
    save_checkpoint(
        run / "best.pt", model=model.state_dict(), config=cfg.to_dict(), epoch=3, step=12
    )
    return model.eval()


def _old_payload(cfg: TrainConfig, model: torch.nn.Module) -> dict:
    """A checkpoint as paintnet wrote it before ``format_version`` and the weights' checksum."""
    return {
        "format": "paintnet-checkpoint-v1",
        "config_json": json.dumps(cfg.to_dict(), sort_keys=True),
        "epoch": 5,
        "step": 20,
        "model": model.state_dict(),
        "optimizer": None,
        "scheduler": None,
        "extra": {},
    }


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    run = tmp_path_factory.mktemp("loader") / "run"
    _save_run(run, _config())
    return run


def _outputs(model: torch.nn.Module, cfg: TrainConfig) -> torch.Tensor:
    pts = np.random.default_rng(1).uniform(-0.5, 0.5, (2, cfg.data.pc_points, 3)).astype("f4")
    groups = compute_groups(pts, cfg.model).to_torch(torch.device("cpu"))
    with torch.no_grad():
        return model(torch.from_numpy(pts), groups=groups)


def test_round_trip_gives_the_same_network_and_says_where_it_came_from(run_dir):
    cfg = _config()
    expected = _outputs(build_model(cfg.model, seed=0).eval(), cfg)
    for source, kind in ((run_dir, "run"), (run_dir / "best.pt", "checkpoint")):
        run = load_run(source)
        assert run.config == cfg
        torch.testing.assert_close(_outputs(run.model, cfg), expected, rtol=0, atol=0)
        assert not run.model.training and run.epoch == 3
        assert run.source is not None and run.source.kind == kind
        assert run.source.checkpoint == run_dir / "best.pt"
        assert run.format_version == FORMAT_VERSION and run.run_dir == str(run_dir)
    vertices = np.array([[0.0, 0, 0], [500.0, 0, 0], [0, 500.0, 0]])
    norm = run.normalization(vertices)
    assert norm.scale_mm == 250.0 and norm == normalization_for(cfg, vertices)
    other = _outputs(build_model(cfg.model, seed=1).eval(), cfg)
    assert not torch.equal(other, expected)  # the comparison can tell two networks apart


def test_a_file_of_the_older_layout_still_loads(tmp_path):
    cfg = _config()
    model = build_model(cfg.model, seed=2).eval()
    torch.save(_old_payload(cfg, model), tmp_path / "old.pt")
    run = load_run(tmp_path / "old.pt")
    assert run.format_version == 1 and run.epoch == 5
    torch.testing.assert_close(_outputs(run.model, cfg), _outputs(model, cfg), rtol=0, atol=0)


def test_a_run_folder_falls_back_to_last_and_a_shipped_name_resolves(tmp_path, run_dir):
    cfg = _config()
    run = tmp_path / "run"
    _save_run(run, cfg)
    (run / "best.pt").rename(run / "last.pt")
    assert load_run(run).checkpoint == str(run / "last.pt")
    shipped = {"tiny-cuboids": run / "last.pt", "gone": tmp_path / "nowhere.pt"}
    src = resolve_source("tiny-cuboids", shipped)
    assert (src.kind, src.checkpoint) == ("shipped", run / "last.pt")
    assert load_run("tiny-cuboids", shipped=shipped).source.kind == "shipped"  # type: ignore[union-attr]
    with pytest.raises(InputError, match="shipped model 'gone' is not installed"):
        resolve_source("gone", shipped)
    # a path that exists wins over a name
    assert resolve_source(run_dir, {str(run_dir): run / "last.pt"}).kind == "run"


def test_open_checkpoint_reads_the_config_without_a_network(run_dir):
    ck = open_checkpoint(run_dir)
    assert ck.config == _config() and ck.epoch == 3
    assert load_checkpoint(run_dir)["path"] == str(run_dir / "best.pt")


def _bad_sources(tmp_path: Path, run_dir: Path) -> dict[str, str]:
    """Path -> the words its one-line error must hold."""
    cfg = _config()
    good = (run_dir / "best.pt").read_bytes()
    model = build_model(cfg.model, seed=0)
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "empty_run").mkdir()
    (bad / "truncated.pt").write_bytes(good[: len(good) // 2])
    # damage bytes inside the largest weight tensor: the archive still reads, the checksum fails
    name, weight = max(model.state_dict().items(), key=lambda kv: kv[1].numel())
    raw = weight.contiguous().numpy().tobytes()
    at = good.find(raw)
    assert at > 0, name
    damaged = bytearray(good)
    damaged[at + 100 : at + 164] = bytes(64)
    (bad / "damaged.pt").write_bytes(bytes(damaged))
    (bad / "notes.txt").write_text("this is not a model\n")
    torch.save(model.state_dict(), bad / "state_dict.pt")  # a torch file, not ours
    old = _old_payload(cfg, model)
    torch.save({**old, "format": "paintnet-checkpoint-v2"}, bad / "newer.pt")
    torch.save({**old, "format": "paintnet-checkpoint-v0"}, bad / "older.pt")
    torch.save({**old, "config_json": json.dumps({"epochs": 0})}, bad / "bad_config.pt")
    wider = build_config("tiny", dataset_scale_mm=250.0, hidden=(32, 32))
    torch.save({**old, "config_json": json.dumps(wider.to_dict())}, bad / "misfit.pt")
    nan = {k: v.clone() for k, v in model.state_dict().items()}
    nan[name].view(-1)[0] = float("nan")
    torch.save({**old, "model": nan}, bad / "nan.pt")
    return {
        str(bad / "missing.pt"): "not found",
        str(bad / "empty_run"): "holds no best.pt or last.pt",
        str(bad / "truncated.pt"): "truncated or corrupt",
        str(bad / "damaged.pt"): "checksum",
        str(bad / "notes.txt"): "not a paintnet checkpoint",
        str(bad / "state_dict.pt"): "not a paintnet checkpoint",
        str(bad / "newer.pt"): "format version 2 is newer than this paintnet reads",
        str(bad / "older.pt"): "format version 0 is older",
        str(bad / "bad_config.pt"): "training config does not build",
        str(bad / "misfit.pt"): "weights do not fit",
        str(bad / "nan.pt"): "NaN",
    }


def _problems(capsys) -> list[str]:
    """stderr without the INFO log lines."""
    return [ln for ln in capsys.readouterr().err.splitlines() if not ln.startswith("INFO ")]


@pytest.fixture(scope="module")
def part(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("part") / "part.obj"
    trimesh.creation.box(extents=(300.0, 200.0, 100.0)).export(path)
    return path


def test_bad_checkpoints_are_one_line_in_predict_and_plan(tmp_path, run_dir, part, capsys):
    cases = _bad_sources(tmp_path, run_dir)
    for command, extra in (("predict", []), ("plan", ["--no-progress"])):
        out = tmp_path / f"{command}_out"
        argv = [command, "--mesh", str(part), "--out", str(out), *extra, "--checkpoint"]
        for path, problem in cases.items():
            capsys.readouterr()
            assert main([*argv, path]) == 2, (command, path)
            err = _problems(capsys)
            assert len(err) == 1, (command, err)
            assert path in err[0] and problem in err[0], (command, err)
            assert "Traceback" not in err[0] and not out.exists()
    capsys.readouterr()
    assert main(["predict", "--mesh", str(part), "--out", str(tmp_path / "ok"),
                 "--checkpoint", str(run_dir)]) == 0  # fmt: skip
    info = json.loads((tmp_path / "ok" / "prediction.json").read_text())
    assert info["checkpoint"] == str(run_dir / "best.pt") and info["epoch"] == 3
