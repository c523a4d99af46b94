"""Issue 25: no traceback on any mesh of a corpus of every supported format and unit.

The corpus (``tests/helpers/mesh_corpus.py``: 48 files built here, none downloaded) holds OBJ,
ASCII and binary PLY and STL, and STEP, in mm, cm, m and in, read with ``--units auto`` or a
given unit, and the messy files real parts come as: holes, flipped patches, non-manifold edges,
touching, overlapping and separate bodies, degenerate and duplicate faces, duplicate vertices,
quads, textures with a lost material file, colours, world coordinates, points without faces,
empty, NaN, truncated and garbage files, a flat sheet, a 1 mm and a 20 m part, a 320 k-face
scan. Each file goes through the real command line in a fresh process: ``paintnet inspect
--json`` for all (``paintnet.cli.main`` per file with its own stdout and stderr file
descriptors, in two processes, ``tests/helpers/cli_batch.py``: an interpreter start costs 2 s),
``paintnet plan --no-sketch`` for a cheap subset (the console script, one process each). A file
either loads, with exactly the unit, size, faces, problems and warnings written down for it, or
is refused with exit status 2 and one stderr line naming the file and the problem; a refused
plan leaves nothing in its output folder.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from paintnet.io.mesh import MESH_SUFFIXES, UNIT_MM
from paintnet.io.trajectory import read_trajectory
from tests.helpers.mesh_corpus import CORPUS, Case

PLAN_FLAGS = ("--no-sketch", "--no-report", "--no-baseline", "--no-progress")


ROOT = Path(__file__).resolve().parents[2]
INSPECT_BATCHES = 2
"""The inspect command lines run in this many fresh processes (``tests/helpers/cli_batch.py``),
side by side with one ``paintnet plan`` process per planned file."""


@dataclass(frozen=True)
class Run:
    rc: int
    stdout: str
    stderr: str


def _paintnet() -> list[str]:
    """The installed console script next to this interpreter, else ``python -m paintnet``."""
    script = Path(sys.executable).with_name("paintnet")
    return [str(script)] if script.is_file() else [sys.executable, "-m", "paintnet"]


def _missing(case: Case) -> bool:
    return case.needs is not None and importlib.util.find_spec(case.needs) is None


def _units(case: Case) -> list[str]:
    return ["--units", case.units] if case.units else []


def _plan(argv: list[str]) -> list[Run]:
    p = subprocess.run([*_paintnet(), *argv], capture_output=True, text=True, timeout=600)
    return [Run(p.returncode, p.stdout, p.stderr)]


def _inspect_batch(folder: Path, i: int, jobs: list[list[str]]) -> list[Run]:
    todo, done = folder / f"batch{i}.json", folder / f"batch{i}_results.json"
    todo.write_text(json.dumps(jobs))
    cmd = [sys.executable, "-m", "tests.helpers.cli_batch", str(todo), str(done)]
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0 and "Traceback" not in p.stderr, p.stderr
    return [Run(**r) for r in json.loads(done.read_text())]


@pytest.fixture(scope="module")
def corpus(tmp_path_factory) -> dict[tuple[str, str], tuple[Path, Run]]:
    """Every corpus file written, inspected and (the subset) planned: (name, command) -> run."""
    folder = tmp_path_factory.mktemp("corpus")
    plans: dict[str, tuple[Path, list[str]]] = {}
    inspects: dict[str, tuple[Path, list[str]]] = {}
    for case in CORPUS:
        if _missing(case):
            continue
        path = folder / case.name
        case.write(path)
        inspects[case.name] = (path, ["inspect", str(path), "--json", *_units(case)])
        if case.plan:
            out = folder / f"{path.stem}{path.suffix.replace('.', '_')}_plan"
            argv = ["plan", "--mesh", str(path), *_units(case), "--out", str(out), *PLAN_FLAGS]
            plans[case.name] = (out, argv)
    names = list(inspects)
    batches = [names[i::INSPECT_BATCHES] for i in range(INSPECT_BATCHES)]
    tasks = [(lambda i=i, b=b: _inspect_batch(folder, i, [inspects[n][1] for n in b]))
             for i, b in enumerate(batches)]  # fmt: skip
    tasks += [(lambda n=n: _plan(plans[n][1])) for n in plans]
    keys = [[(n, "inspect") for n in b] for b in batches] + [[(n, "plan")] for n in plans]
    with ThreadPoolExecutor(max_workers=max(2, os.cpu_count() or 1)) as pool:
        results = list(pool.map(lambda task: task(), tasks))
    where = {**{(n, "inspect"): inspects[n][0] for n in inspects},
             **{(n, "plan"): plans[n][0] for n in plans}}  # fmt: skip
    return {
        k: (where[k], r)
        for ks, rs in zip(keys, results, strict=True)
        for k, r in zip(ks, rs, strict=True)
    }


def _by_name(case: Case) -> str:
    return case.name


def _no_traceback(run: Run) -> None:
    assert "Traceback" not in run.stderr and "Traceback" not in run.stdout, run.stderr


def _assert_refused(run: Run, command: str, path: Path, error: str) -> None:
    """Exit status 2, and stderr one line: the command, the file, the problem."""
    _no_traceback(run)
    assert run.rc == 2, (run.rc, run.stderr)
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1, run.stderr
    assert lines[0].startswith(f"paintnet {command}: error: {path}: "), lines[0]
    assert error in lines[0], lines[0]


@pytest.mark.parametrize("case", CORPUS, ids=_by_name)
def test_inspect(case: Case, corpus):
    if _missing(case):
        pytest.skip(f"{case.name} needs {case.needs} (the cad extra), which is not installed")
    path, run = corpus[(case.name, "inspect")]
    if not case.loads:
        _assert_refused(run, "inspect", path, case.error)
        assert run.stdout == ""
        return
    _no_traceback(run)
    assert run.rc == 0, run.stderr
    lines = run.stderr.strip().splitlines()
    assert all(ln.startswith(("INFO ", "WARNING ")) for ln in lines), run.stderr  # logs only
    warnings = [ln for ln in lines if ln.startswith("WARNING ")]
    assert len(warnings) == len(case.warns), warnings
    for want, line in zip(case.warns, warnings, strict=True):
        assert want in line and case.name in line, (want, line)
    rep = json.loads(run.stdout)  # stdout is the report and nothing else
    assert rep["read_in_units"] == case.read_in
    side = float(np.max(np.subtract(rep["bbox_max_mm"], rep["bbox_min_mm"])))
    np.testing.assert_allclose(side, case.largest_side_mm, rtol=1e-5)
    if case.faces is not None:
        assert rep["faces"] == case.faces
    if case.watertight is not None:
        assert rep["watertight"] is case.watertight
    if case.problems:
        found = "; ".join(rep["mesh_problems"])
        assert all(p in found for p in case.problems), found
    else:
        assert rep["mesh_problems"] == "none"


PLANNED = [c for c in CORPUS if c.plan]


@pytest.mark.parametrize("case", PLANNED, ids=_by_name)
def test_plan(case: Case, corpus):
    if _missing(case):
        pytest.skip(f"{case.name} needs {case.needs} (the cad extra), which is not installed")
    out, run = corpus[(case.name, "plan")]
    path = out.parent / case.name
    if not case.loads:
        _assert_refused(run, "plan", path, case.error)
        assert not out.exists() or not any(out.iterdir())  # nothing half-written
        return
    _no_traceback(run)
    assert run.rc == 0, run.stderr
    assert run.stdout.startswith("plan: ") and f"-> {out}" in run.stdout
    plan = json.loads((out / "plan.json").read_text())
    assert plan["final"]["paintable_above_target_percent"] >= 99.0
    # the program is in millimetres in the part's frame: as wide as the part (a part read in
    # the wrong unit would be 1000 or 25 times off), at most a spray footprint beyond each side
    poses = read_trajectory(out / "trajectory.txt").poses
    width = float(np.ptp(poses[:, :3], axis=0).max())
    assert case.largest_side_mm <= width <= case.largest_side_mm + 2 * 200.0, width


def test_the_corpus_covers_every_format_unit_and_outcome():
    """What issue 25 asks of the corpus, so that trimming it cannot go unnoticed."""
    assert len(CORPUS) >= 30 and len({c.name for c in CORPUS}) == len(CORPUS)
    suffixes = {Path(c.name).suffix for c in CORPUS}
    assert set(MESH_SUFFIXES) <= suffixes
    loaded = [c for c in CORPUS if c.loads]
    for encoding in ("ascii", "binary"):  # the writers are named after what they write
        for fmt in ("ply", "stl"):
            assert any(c.name.endswith(f"{encoding}.{fmt}") for c in loaded), (encoding, fmt)
    assert set(UNIT_MM) | {"step"} <= {c.read_in for c in loaded}
    assert {"m", "in"} <= {c.read_in for c in loaded if c.units is None}  # auto decides
    assert {"mm", "cm", "m", "in"} <= {c.units for c in loaded if c.units}  # or it is given
    assert sum(not c.loads for c in CORPUS) >= 10 and sum(c.plan and not c.loads for c in CORPUS)
    assert max(c.faces or 0 for c in loaded) > 100_000
    sides = [c.largest_side_mm for c in loaded]
    assert min(sides) <= 1.0 and max(sides) >= 20_000.0
