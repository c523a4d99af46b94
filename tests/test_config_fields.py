"""Configs generate their command line and their JSON: flags from fields, dicts and back."""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass, field

import pytest

from paintnet.cli.fields import add_config_arguments, field_docs, given_values
from paintnet.config_keys import config_from_dict, config_to_dict, setting
from paintnet.errors import InputError


@dataclass(frozen=True)
class _Inner:
    widths: tuple[int, ...] = (1, 2)


@dataclass(frozen=True)
class _Demo:
    """A config like the real ones.

    Attributes:
        speed_mm_s: how fast the gun moves,
            along the stroke.
    """

    speed_mm_s: float = setting(400.0, low=0, low_open=True)
    passes: int = setting(3, low=1)
    """Number of ``raster`` passes (:mod:`paintnet.planners`)."""
    mode: str = setting("fast", "how to run", choices=("fast", "exact"))
    share: float | None = setting(None, low=0, high=1, high_open=True)
    verbose: bool = False
    hidden: str = setting("x", cli=False)
    pairs: tuple[tuple[int, int], ...] = ((1, 0), (4, 1))
    inner: _Inner = field(default_factory=_Inner)


def _parser(**kw):
    p = argparse.ArgumentParser(exit_on_error=False)
    names = add_config_arguments(p, _Demo, **kw)
    return p, names


def test_docs_come_from_attribute_docstrings_and_the_attributes_section():
    docs = field_docs(_Demo)
    assert docs["speed_mm_s"] == "how fast the gun moves, along the stroke."
    assert docs["passes"] == "Number of ``raster`` passes (:mod:`paintnet.planners`)."


def test_flags_types_ranges_choices_and_help():
    p, names = _parser(names=("speed_mm_s", "passes", "mode", "share", "verbose"))
    assert names == ["speed_mm_s", "passes", "mode", "share", "verbose"]
    args = p.parse_args(["--speed-mm-s", "250", "--passes", "2", "--verbose", "--share", "0.5"])
    assert given_values(args, names) == {
        "speed_mm_s": 250.0,
        "passes": 2,
        "share": 0.5,
        "verbose": True,
    }
    assert given_values(p.parse_args([]), names) == {}  # nothing given: nothing overridden
    for bad in (["--passes", "0"], ["--speed-mm-s", "-1"], ["--share", "1"], ["--mode", "slow"]):
        with pytest.raises(argparse.ArgumentError):
            p.parse_args(bad)
    helps = {a.dest: a.help for a in p._actions}
    assert helps["passes"] == "Number of raster passes (paintnet.planners)"
    assert helps["mode"] == "how to run"


def test_default_selection_skips_cli_false_and_shows_defaults():
    p, names = _parser(exclude=("pairs", "inner"), show_defaults=True)
    assert "hidden" not in names and "speed_mm_s" in names
    assert next(a for a in p._actions if a.dest == "passes").help.endswith("(default 3)")
    with pytest.raises(TypeError, match="no command-line type"):
        _parser()  # a tuple field has no flag type: it must be excluded


def test_dict_round_trip_restores_tuples_and_nested_configs():
    cfg = _Demo(pairs=((2, 1),), inner=_Inner((8,)))
    d = json.loads(json.dumps(config_to_dict(cfg)))
    assert d["pairs"] == [[2, 1]] and d["inner"] == {"widths": [8]}
    assert config_from_dict(_Demo, d, "demo config") == cfg
    assert config_from_dict(_Demo, {}, "demo config") == _Demo()
    with pytest.raises(InputError, match="unknown demo config keys"):
        config_from_dict(_Demo, {"sped_mm_s": 1}, "demo config")
    with pytest.raises(InputError, match="unknown _Inner keys"):
        config_from_dict(_Demo, {"inner": {"width": [1]}}, "demo config")


def test_the_real_configs_round_trip():
    from paintnet.experiments.budget import BUDGETS, Budget
    from paintnet.planners.raster import RasterConfig
    from paintnet.sim.params import SprayParams
    from paintnet.train.config import PRESETS, TrainConfig, build_config

    for cfg in [build_config(name) for name in PRESETS]:
        assert TrainConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    for b in BUDGETS.values():
        assert Budget.from_dict(json.loads(json.dumps(b.to_dict()))) == b
    for cls in (SprayParams, RasterConfig):
        assert cls.from_dict(json.loads(json.dumps(cls().to_dict()))) == cls()
