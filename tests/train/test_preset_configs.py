"""``paintnet train --print-config`` for every preset and a few override combinations, compared
with a recording (``preset_configs.json``) made before presets became :class:`TrainConfig`
instances: how a preset and overrides combine (K* and the multipath stroke size re-derived from
the result, overlap dropping to 0 under a small λ) must not drift.

A preset changed on purpose is recorded again with
``.venv/bin/python -m tests.train.test_preset_configs`` (and the diff reviewed).
"""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import pytest

from paintnet.cli import main
from paintnet.train.config import PRESETS

RECORDING = Path(__file__).with_name("preset_configs.json")
OVERRIDES = (
    (),
    ("--lambda-points", "1"),
    ("--lambda-points", "2"),
    ("--lambda-points", "8", "--overlap", "2"),
    ("--kind", "multipath", "--num-strokes", "8"),
    ("--kind", "multipath", "--stroke-points", "50"),
    ("--kind", "masks", "--pred-poses", "300"),
    ("--pred-poses", "600"),
    ("--category", "windows,shelves", "--epochs", "7", "--seed", "3"),
)


def _print_config(preset: str, flags: tuple[str, ...]) -> tuple[int, str]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        rc = main(["train", "--preset", preset, "--print-config", *flags])
    return rc, out.getvalue()


def _case(preset: str, flags: tuple[str, ...]) -> str:
    return " ".join((preset, *flags))


def _record() -> None:
    cases = {}
    for preset in sorted(PRESETS):
        for flags in OVERRIDES:
            rc, text = _print_config(preset, flags)
            cases[_case(preset, flags)] = json.loads(text) if rc == 0 else {"exit": rc}
    lines = [f"  {json.dumps(k)}: {json.dumps(v, ensure_ascii=False)}" for k, v in cases.items()]
    RECORDING.write_text("{\n" + ",\n".join(lines) + "\n}\n", encoding="utf-8")


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_print_config_matches_the_recording(preset):
    recorded = json.loads(RECORDING.read_text(encoding="utf-8"))
    for flags in OVERRIDES:
        want = recorded[_case(preset, flags)]
        rc, text = _print_config(preset, flags)
        if "exit" in want:
            assert rc == want["exit"] and not text, _case(preset, flags)
        else:
            assert rc == 0 and text == json.dumps(want, indent=2) + "\n", _case(preset, flags)


def test_every_preset_is_recorded():
    recorded = json.loads(RECORDING.read_text(encoding="utf-8"))
    assert {k.split()[0] for k in recorded} == set(PRESETS)


if __name__ == "__main__":
    _record()
