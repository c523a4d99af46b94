"""A missing optional extra never crashes a core command: the part needing it is skipped with one
warning naming the extra (or, where exactly that output was asked for, one error line)."""

from __future__ import annotations

import json
import logging
import sys

import numpy as np
import pytest
import trimesh

from paintnet.cli import main
from paintnet.io.trajectory import write_trajectory
from tests.helpers.tiny_dataset import box_program

EXT = np.array([600.0, 400.0, 300.0])


def _hide(monkeypatch, *modules: str) -> None:
    """Make ``import module`` fail as if it were not installed."""
    for m in modules:
        for name in [n for n in sys.modules if n == m or n.startswith(m + ".")]:
            monkeypatch.delitem(sys.modules, name)
        monkeypatch.setitem(sys.modules, m, None)


@pytest.fixture
def part(tmp_path):
    trimesh.creation.box(extents=EXT).export(tmp_path / "part.obj")
    write_trajectory(tmp_path / "expert.txt", box_program(EXT))
    return tmp_path


def _warnings(caplog) -> list[str]:
    return [r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING]


def test_simulate_without_matplotlib_skips_the_picture(part, monkeypatch, capsys):
    _hide(monkeypatch, "matplotlib", "mpl_toolkits")
    out = part / "sim"
    rc = main(["simulate", "--mesh", str(part / "part.obj"), "--trajectory",
                   str(part / "expert.txt"), "--out", str(out), "--max-edge-mm", "40"])  # fmt: skip
    assert rc == 0
    report = json.loads((out / "report.json").read_text())
    assert report["files"]["png"] is None and not (out / "coverage.png").exists()
    assert (out / "coverage.ply").is_file() and report["mean_film_um"] > 0
    (line,) = [w for w in capsys.readouterr().err.splitlines() if "is not installed" in w]
    assert line.startswith("WARNING") and "coverage.png" in line and "paintnet[viz]" in line


def test_view_without_matplotlib(part, monkeypatch, capsys):
    _hide(monkeypatch, "matplotlib", "mpl_toolkits")
    args = ["view", "--mesh", str(part / "part.obj"), "--trajectory", str(part / "expert.txt")]
    assert main([*args, "--out", str(part / "view.png")]) == 2
    (err,) = [e for e in capsys.readouterr().err.splitlines() if "error" in e]
    assert "paintnet[viz]" in err and ".html" in err
    assert main([*args, "--out", str(part / "view.html")]) == 0  # the viewer needs no extra


def test_training_log_without_tensorboard(tmp_path, monkeypatch, caplog):
    from paintnet.train.logs import MetricsLog

    _hide(monkeypatch, "tensorboard", "torch.utils.tensorboard")
    with caplog.at_level(logging.WARNING):
        tl = MetricsLog(tmp_path / "run")
    assert tl._tb is None
    (line,) = [w for w in _warnings(caplog) if "tensorboard" in w]
    assert "paintnet[track]" in line


def test_plan_without_matplotlib_skips_the_report(part, monkeypatch, capsys):
    _hide(monkeypatch, "matplotlib", "mpl_toolkits")
    out = part / "plan"
    argv = ["plan", "--mesh", str(part / "part.obj"), "--out", str(out), "--no-sketch",
            "--no-baseline", "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    plan = json.loads((out / "plan.json").read_text())
    assert plan["files"]["report"] is None and not (out / "report.html").exists()
    (line,) = [w for w in capsys.readouterr().err.splitlines() if "is not installed" in w]
    assert line.startswith("WARNING") and "report.html" in line and "paintnet[viz]" in line
