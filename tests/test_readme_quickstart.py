"""The README's quick start runs verbatim in a folder holding a user's ``part.obj`` and
``expert.txt``; every other ``paintnet`` command the README shows is at least a valid command."""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from paintnet.cli import build_parser
from paintnet.synth.generate import generate_dataset

README = Path(__file__).resolve().parents[1] / "README.md"
FENCE = re.compile(r"^```(\w*)\n(.*?)^```", re.M | re.S)


def quick_start_lines(text: str) -> list[str]:
    """The command lines of the first fenced block under ``## Quick start``."""
    section = text.split("\n## Quick start", 1)[1].split("\n## ", 1)[0]
    block = FENCE.search(section)
    assert block, "README: no code block under ## Quick start"
    lines = [ln.strip() for ln in block.group(2).splitlines()]
    return [ln for ln in lines if ln and not ln.startswith("#")]


def other_commands(text: str) -> list[str]:
    """``paintnet ...`` lines of every other shell block, and inline ``paintnet ... --flag``."""
    qs = set(quick_start_lines(text))
    found = []
    for lang, body in FENCE.findall(text):
        if lang in ("bash", "sh", ""):
            found += [ln.strip() for ln in body.splitlines()]
    found += re.findall(r"`((?:\.venv/bin/)?paintnet [^`]*--[^`]*)`", text)
    cmds = [c for c in found if re.match(r"(\.venv/bin/)?paintnet ", c) and c not in qs]
    return list(dict.fromkeys(cmds))


def _argv(line: str) -> list[str]:
    argv = shlex.split(line, comments=True)
    assert argv[0].endswith("paintnet"), line
    return argv[1:]


def test_the_quick_start_is_the_commands_a_new_user_needs():
    lines = quick_start_lines(README.read_text(encoding="utf-8"))
    commands = [_argv(ln)[0] for ln in lines]
    for needed in ("generate", "train", "predict", "simulate", "plan-raster"):
        assert needed in commands, f"quick start lacks paintnet {needed}"
    assert all(ln.startswith("paintnet ") for ln in lines), "quick start lines run `paintnet`"


def test_the_quick_start_opens_with_a_plan_by_the_shipped_model():
    """Issue 24: a new user's first line plans the part with nothing but the part."""
    first = quick_start_lines(README.read_text(encoding="utf-8"))[0]
    assert shlex.split(first, comments=True) == ["paintnet", "plan", "--mesh", "part.obj",
                                                 "--out", "plan"]  # fmt: skip


def test_other_readme_commands_parse():
    parser = build_parser()
    cmds = other_commands(README.read_text(encoding="utf-8"))
    assert cmds, "README shows no other paintnet command"
    for line in cmds:
        try:
            parser.parse_args(_argv(line))
        except SystemExit as e:
            pytest.fail(f"README command does not parse (exit {e.code}): {line}")


@pytest.fixture
def user_folder(tmp_path_factory):
    """A folder holding what a new user brings: a part and its expert program."""
    src = tmp_path_factory.mktemp("source")
    generate_dataset(src, "cuboids", 1, seed=7)
    sample = next(p for p in (src / "cuboids").iterdir() if p.is_dir())
    work = tmp_path_factory.mktemp("user")
    shutil.copy(sample / f"{sample.name}.obj", work / "part.obj")
    shutil.copy(sample / "trajectory.txt", work / "expert.txt")
    return work


def test_quick_start_runs_verbatim(user_folder):
    bin_dir = Path(sys.executable).parent
    assert (bin_dir / "paintnet").is_file(), "run the tests with the venv's python"
    env = {**os.environ, "PATH": f"{bin_dir}{os.pathsep}{os.environ.get('PATH', '')}"}
    env.pop("PAINTNET_ROOT", None)
    for line in quick_start_lines(README.read_text(encoding="utf-8")):
        res = subprocess.run(
            ["bash", "-c", line], cwd=user_folder, env=env, capture_output=True, text=True,
            timeout=600,
        )  # fmt: skip
        tail = "\n".join((res.stdout + res.stderr).strip().splitlines()[-15:])
        assert res.returncode == 0, f"README quick start line failed:\n  {line}\n{tail}"
        assert "Traceback" not in res.stderr, f"{line}\n{tail}"
        argv = _argv(line)
        if "--out" in argv:  # what the line promised is there
            out = argv[argv.index("--out") + 1]
            assert (user_folder / out).exists(), f"{line}: wrote no {out}"
