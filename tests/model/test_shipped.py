"""Shipped models (:mod:`paintnet.model.shipped`): the half-precision file, the registry, the
SHA-256 check, ``paintnet models`` and ``paintnet plan`` sketching with the default model.

A tiny untrained network stands in for the shipped one in a registry of the test's own; the
last tests check the registry paintnet itself ships.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from paintnet.cli import main
from paintnet.errors import InputError
from paintnet.model import shipped
from paintnet.model.build import build_model, compute_groups
from paintnet.model.checkpoint import load_checkpoint, save_checkpoint
from paintnet.model.runs import load_run, resolve_source
from paintnet.train.config import TrainConfig, build_config


def _config() -> TrainConfig:
    return build_config("tiny", dataset_scale_mm=400.0, precision="fp32")


def _outputs(model: torch.nn.Module, cfg: TrainConfig) -> torch.Tensor:
    pts = np.random.default_rng(3).uniform(-0.5, 0.5, (2, cfg.data.pc_points, 3)).astype("f4")
    groups = compute_groups(pts, cfg.model).to_torch(torch.device("cpu"))
    with torch.no_grad():
        return model(torch.from_numpy(pts), groups=groups)


@pytest.fixture(scope="module")
def registry(tmp_path_factory) -> Path:
    """A registry of one model, ``tiny-v1``, the default, written as paintnet ships its own."""
    root = tmp_path_factory.mktemp("shipped")
    cfg = _config()
    model = build_model(cfg.model, seed=0)
    full = root / "run" / "best.pt"
    save_checkpoint(full, model=model.state_dict(), config=cfg.to_dict(), epoch=7, step=70)
    reg = root / "weights" / "models.json"
    reg.parent.mkdir()
    for name in ("tiny-v0", "tiny-v1"):  # the second replaces the first as the default
        model = shipped.register_model(
            full, name, reg, summary="a tiny test network", categories=["cuboids"],
            trained={"budget": "none"}, figures={},
        )  # fmt: skip
        assert model.file == reg.parent / f"{name}.pt"
    models, default = shipped.read_registry(reg)
    assert default == "tiny-v1" and set(models) == {"tiny-v0", "tiny-v1"}
    shipped.register_model(
        full,
        "tiny-v1",
        reg,
        summary="a tiny test network",
        categories=["cuboids"],
        trained={"budget": "none"},
        figures={},
    )  # fmt: skip: a name registered again is one entry, its file rewritten
    data = json.loads(reg.read_text())
    (reg.parent / "tiny-v0.pt").unlink()
    del data["models"]["tiny-v0"]
    reg.write_text(json.dumps(data))
    return reg


def test_the_half_file_is_half_the_weights_and_predicts_as_the_full_one(registry):
    cfg = _config()
    full = load_checkpoint(registry.parent.parent / "run" / "best.pt")
    half = load_checkpoint(registry.parent / "tiny-v1.pt")
    assert set(half["model"]) == set(full["model"])
    for name, t in half["model"].items():
        src = full["model"][name]
        assert t.dtype == (torch.float16 if src.is_floating_point() else src.dtype), name
        torch.testing.assert_close(t.float(), src.float(), rtol=1e-3, atol=1e-4)  # fp16 rounding
    assert half["optimizer"] is None and "rng" not in half and half["epoch"] == 7
    assert half["config"] == full["config"]
    ref = _outputs(build_model(cfg.model, seed=0).eval(), cfg)
    run = load_run("tiny-v1", shipped=shipped.shipped_models(registry))
    assert next(run.model.parameters()).dtype == torch.float32  # loaded into the fp32 network
    torch.testing.assert_close(_outputs(run.model, cfg), ref, rtol=2e-2, atol=2e-3)
    assert run.source is not None and run.source.kind == "shipped" and run.epoch == 7
    size = (registry.parent / "tiny-v1.pt").stat().st_size
    assert size < 0.6 * (registry.parent.parent / "run" / "best.pt").stat().st_size


def test_default_names_the_default_model_and_a_path_wins_over_a_name(registry, tmp_path):
    models = shipped.shipped_models(registry)
    assert set(models) == {"tiny-v1", "default"} and models["default"] == models["tiny-v1"]
    assert resolve_source("default", models).checkpoint == registry.parent / "tiny-v1.pt"
    (tmp_path / "default").mkdir()
    shutil.copy(registry.parent / "tiny-v1.pt", tmp_path / "default" / "best.pt")
    import os

    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        assert resolve_source("default", models).kind == "run"
    finally:
        os.chdir(cwd)


def test_a_damaged_or_missing_file_is_one_line_saying_how_to_restore_it(registry, tmp_path):
    weights = tmp_path / "weights"
    shutil.copytree(registry.parent, weights)
    models = shipped.shipped_models(weights / "models.json")
    f = weights / "tiny-v1.pt"
    data = bytearray(f.read_bytes())
    data[len(data) // 2] ^= 0xFF  # one flipped byte, same size
    f.write_bytes(bytes(data))
    for damage in ("flipped", "truncated", "missing"):
        if damage == "truncated":
            f.write_bytes(bytes(data[: len(data) // 3]))
        if damage == "missing":
            f.unlink()
        with pytest.raises(InputError) as e:
            load_run("default", shipped=models)
        msg = str(e.value)
        assert "tiny-v1.pt" in msg and "restore it" in msg and "\n" not in msg, msg
        assert ("missing" if damage == "missing" else "damaged") in msg


def test_a_malformed_registry_is_one_line(tmp_path):
    reg = tmp_path / "models.json"
    for text, why in (
        ("{not json", "malformed"),
        ('{"models": {"a": {"file": "a.pt"}}}', "malformed"),
        ('{"default": "b", "models": {}}', "not one of its models"),
    ):
        reg.write_text(text)
        with pytest.raises(InputError, match=why):
            shipped.read_registry(reg)
    assert shipped.read_registry(tmp_path / "none.json") == ({}, None)


def test_paintnet_models_lists_and_checks_the_registry(registry, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(shipped, "REGISTRY", registry)
    assert main(["models"]) == 0
    out = capsys.readouterr().out
    assert "tiny-v1 (default: --checkpoint default): a tiny test network" in out
    assert "tiny-v1.pt" in out and "cuboids" in out
    assert main(["models", "--json", "--check"]) == 0
    data = json.loads(capsys.readouterr().out)
    entry = data["models"]["tiny-v1"]
    assert data["default"] == "tiny-v1" and entry["sha256"] == shipped.file_sha256(entry["file"])
    bad = tmp_path / "weights"
    shutil.copytree(registry.parent, bad)
    (bad / "tiny-v1.pt").write_bytes(b"PK\x03\x04 not the shipped bytes")
    monkeypatch.setattr(shipped, "REGISTRY", bad / "models.json")
    assert main(["models", "--check"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "damaged" in err and "tiny-v1.pt" in err


@pytest.fixture(scope="module")
def part(tmp_path_factory) -> Path:
    import trimesh

    mesh = tmp_path_factory.mktemp("part") / "box.obj"
    trimesh.creation.box((200.0, 150.0, 80.0)).export(mesh)
    return mesh


def test_plan_without_a_sketch_source_sketches_with_the_default_model(
    registry, part, tmp_path, monkeypatch, capsys
):
    monkeypatch.setattr(shipped, "REGISTRY", registry)
    out = tmp_path / "plan"
    argv = ["plan", "--mesh", str(part), "--out", str(out), "--no-report", "--no-baseline"]
    assert main([*argv, "--format", "csv"]) == 0
    err = capsys.readouterr().err
    said = [ln for ln in err.splitlines() if "shipped model" in ln]
    assert len(said) == 1 and "'tiny-v1'" in said[0], err
    inputs = json.loads((out / "plan.json").read_text())["inputs"]
    assert inputs["shipped_model"] == "default"
    assert Path(inputs["checkpoint"]) == (registry.parent / "tiny-v1.pt").resolve()


def test_plan_with_damaged_default_weights_writes_nothing(registry, part, tmp_path, monkeypatch):
    bad = tmp_path / "weights"
    shutil.copytree(registry.parent, bad)
    (bad / "tiny-v1.pt").write_bytes((bad / "tiny-v1.pt").read_bytes()[:-10])
    monkeypatch.setattr(shipped, "REGISTRY", bad / "models.json")
    out = tmp_path / "plan"
    assert main(["plan", "--mesh", str(part), "--out", str(out), "--no-report"]) == 2
    assert not out.exists()
    monkeypatch.setattr(shipped, "REGISTRY", tmp_path / "no-registry.json")
    assert main(["plan", "--mesh", str(part), "--out", str(out), "--no-report"]) == 2
    assert not out.exists()


def test_paintnet_ships_an_intact_small_default_model_of_the_four_categories():
    """Issue 24: the registry paintnet itself ships names a default whose file is installed,
    matches its SHA-256, stays small (fp16, ≤ 15 MB), covers the four PaintNet categories
    with held-out figures for each, and loads into a network that predicts finite poses."""
    models, default = shipped.read_registry()
    assert default is not None, "paintnet ships no default model"
    model = models[default]
    assert shipped.verified_file(model) == model.file
    assert model.size_bytes <= 15_000_000
    four = {"cuboids", "windows", "shelves", "containers"}
    assert four <= set(model.categories)
    per_category = model.figures["per_category"]
    assert set(model.categories) <= set(per_category)
    for name in model.categories:
        assert per_category[name]["parts"] >= 5 and np.isfinite(per_category[name]["PCD"])
    assert str(model.trained.get("data", "")) not in ("", "rehearsal")
    run = load_run(shipped.DEFAULT)
    assert run.source is not None and run.source.kind == "shipped"
    assert torch.isfinite(_outputs(run.model, run.config)).all()
