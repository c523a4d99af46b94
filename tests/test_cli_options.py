"""Every numeric flag of every command has a valid range (one helper, paintnet.cli.options);
bad values are one line and exit status 2, before anything is read or written."""

from __future__ import annotations

import argparse

import pytest

from paintnet.cli import build_parser, main
from paintnet.cli import options as o


def _subcommands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


@pytest.mark.parametrize(
    ("kind", "good", "bad"),
    [
        (o.positive_float, ["1e-9", "3", "120.5"], ["0", "-1", "nan", "inf", "x", ""]),
        (o.non_negative_float, ["0", "0.15", "1e6"], ["-1e-9", "-inf", "nan"]),
        (o.positive_int, ["1", "300"], ["0", "-3", "1.5", "two"]),
        (o.non_negative_int, ["0", "7"], ["-1", "0.0"]),
        (o.int_at_least(5), ["5", "6"], ["4"]),
        (o.fraction, ["0", "0.5", "1"], ["-0.1", "1.01"]),
        (o.fraction_below_one, ["0", "0.99"], ["1", "-0.5"]),
        (o.positive_fraction, ["1", "0.01"], ["0"]),
        (o.percent, ["0", "100"], ["100.5", "-1"]),
        (o.float_in(0, 90, low_open=True, high_open=True), ["45"], ["0", "90"]),
        (o.float_at_least(1), ["1", "8"], ["0.99"]),
    ],
)
def test_ranges(kind, good, bad):
    for text in good:
        assert kind(text) == (int(text) if kind.kind is int else float(text))
    for text in bad:
        with pytest.raises(argparse.ArgumentTypeError):
            kind(text)
    assert isinstance(kind(good[0]), kind.kind)


def test_range_messages_read_like_the_rule():
    assert str(o.positive_float) == "a number > 0"
    assert str(o.fraction_below_one) == "a number in [0, 1)"
    assert str(o.int_at_least(2)) == "an integer >= 2"
    with pytest.raises(argparse.ArgumentTypeError, match=r"must be a number >= 0, got -1"):
        o.non_negative_float("-1")


def test_every_numeric_flag_of_every_command_has_a_range():
    """No command may take a bare ``type=int`` or ``type=float``: it would accept -1 and NaN."""
    bare = []
    for name, sub in _subcommands().items():
        for action in sub._actions:
            if action.type in (int, float):
                bare.append(f"paintnet {name} {'/'.join(action.option_strings) or action.dest}")
    assert not bare, f"numeric flags without a range (use paintnet.cli.options): {bare}"


def test_every_command_reading_a_part_takes_units():
    """Commands with --mesh or --points also take --units and --strict-mesh."""
    missing = []
    for name, sub in _subcommands().items():
        flags = {s for a in sub._actions for s in a.option_strings}
        if flags & {"--mesh", "--points"} and not {"--units", "--strict-mesh"} <= flags:
            missing.append(name)
    assert not missing, f"commands reading a mesh or cloud without --units: {missing}"


def test_join_rejects_a_negative_tau(tmp_path, capsys):
    rc = main(["join", "--segments", "s.txt", "--scale-mm", "900", "--tau", "-1",
               "--out", str(tmp_path / "o")])  # fmt: skip
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--tau" in err and ">= 0" in err
    assert not (tmp_path / "o").exists()


def test_generate_into_an_existing_file(tmp_path, capsys):
    f = tmp_path / "notes.txt"
    f.write_text("mine\n")
    rc = main(["generate", "--category", "cuboids", "--num-samples", "1", "--out", str(f)])
    assert rc == 2
    lines = [x for x in capsys.readouterr().err.splitlines() if "error" in x]
    assert len(lines) == 1 and "notes.txt" in lines[0] and "folder" in lines[0]
    assert f.read_text() == "mine\n"


@pytest.mark.parametrize(
    "argv",
    [
        ["generate", "--category", "cuboids", "--num-samples", "0", "--out", "x"],
        ["plan-raster", "--mesh", "p.obj", "--out", "x", "--overlap", "1"],
        ["simulate", "--mesh", "p.obj", "--trajectory", "t.txt", "--out", "x", "--step-mm", "0"],
        ["train", "--epochs", "0", "--out", "x"],
        ["train", "--val-fraction", "1", "--out", "x"],
        ["export", "--trajectory", "t.txt", "--format", "csv", "--out", "x", "--gun-speed-mm-s",
         "-5"],
        ["predict", "--checkpoint", "r", "--mesh", "p.obj", "--out", "x", "--tau", "nan"],
        ["demo", "--epochs", "-1"],
    ],
)  # fmt: skip
def test_bad_numbers_stop_before_any_work(argv, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "must be" in err or "finite" in err
    assert not (tmp_path / "x").exists()
