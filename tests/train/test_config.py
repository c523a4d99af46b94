"""Presets, config JSON round trips and CLI overrides of the training config."""

from __future__ import annotations

import argparse
import json

import pytest

from paintnet.cli import train as train_cli
from paintnet.errors import InputError
from paintnet.train.config import PRESETS, TrainConfig, build_config


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_every_preset_builds_and_round_trips(name):
    cfg = build_config(name)
    back = TrainConfig.from_dict(json.loads(json.dumps(cfg.to_dict())))
    assert back == cfg
    assert cfg.preset == name


@pytest.mark.parametrize(
    ("name", "traj", "k"),
    [
        ("paper-cuboids", 2000, 666),
        ("paper-windows", 500, 166),
        ("paper-shelves", 4000, 1333),
        ("paper-containers", 1000, 333),
    ],
)
def test_paper_presets_hold_the_papers_values(name, traj, k):
    cfg = build_config(name)
    assert cfg.data.traj_points == traj
    assert cfg.model.num_segments == k
    assert (cfg.data.lambda_points, cfg.data.overlap, cfg.data.pc_points) == (4, 1, 5120)
    assert (cfg.epochs, cfg.lr_step_size, cfg.lr_gamma, cfg.batch_size, cfg.lr) == (
        1200,
        400,
        0.5,
        32,
        1e-3,
    )
    assert cfg.alpha == 0.5 and cfg.data.normalization == "per-dataset"
    assert cfg.model.encoder.levels[0].npoint == 512 and cfg.model.hidden == (1024, 1024)


def test_quick_preset_is_small():
    cfg = build_config("quick")
    assert cfg.data.pc_points <= 2048 and cfg.model.encoder.out_dim < 1024
    # ~1.2 s per epoch on ~100 parts on 2 idle cores: a few minutes in all
    assert cfg.epochs <= 200 and cfg.batch_size <= 8
    assert cfg.head_init == "template" and cfg.precision == "fp32"


def test_baselines_through_overrides():
    pw = build_config("paper-cuboids", lambda_points=1)
    assert (pw.data.lambda_points, pw.data.overlap, pw.model.num_segments) == (1, 0, 2000)
    l10 = build_config("paper-cuboids", lambda_points=10)
    assert l10.model.num_segments == (2000 - 10) // 9 + 1
    mp = build_config("paper-cuboids", kind="multipath", num_strokes=6)
    assert mp.model.output_shape == (6, 2000 // 6)
    assert TrainConfig.from_dict(json.loads(json.dumps(mp.to_dict()))) == mp


def test_bad_overrides_are_input_errors():
    with pytest.raises(InputError):
        build_config("quick", not_a_key=1)
    with pytest.raises(InputError):
        build_config("nope")
    with pytest.raises(InputError):
        build_config("quick", epochs=0)
    with pytest.raises(InputError):
        TrainConfig.from_dict({"bogus": 1})


def test_every_cli_flag_reaches_the_config():
    p = argparse.ArgumentParser()
    train_cli.add_arguments(p)
    args = p.parse_args(
        [
            "--preset",
            "paper-windows",
            "--category",
            "a,b",
            "--epochs",
            "7",
            "--batch-size",
            "6",
            "--lambda-points",
            "10",
            "--overlap",
            "2",
            "--seed",
            "3",
            "--lr",
            "0.01",
            "--traj-points",
            "800",
            "--pc-points",
            "1024",
            "--device",
            "cpu",
            "--precision",
            "fp32",
            "--train-fraction",
            "0.5",
            "--encoder",
            "small",
            "--lr-step-size",
            "9",
        ]
    )
    overrides = {key: getattr(args, key) for key in args.override_keys}
    overrides["categories"] = ("a", "b")
    cfg = build_config(args.preset, **overrides)
    assert cfg.categories == ("a", "b")
    assert (cfg.epochs, cfg.batch_size, cfg.seed, cfg.lr, cfg.lr_step_size) == (7, 6, 3, 0.01, 9)
    assert (cfg.data.lambda_points, cfg.data.overlap, cfg.data.traj_points) == (10, 2, 800)
    assert cfg.data.pc_points == 1024 and cfg.data.seed == 3
    assert (cfg.device, cfg.precision, cfg.train_fraction) == ("cpu", "fp32", 0.5)
    assert cfg.model.num_segments == (800 - 10) // 8 + 1
