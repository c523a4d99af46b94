"""A catalogue of parts: ``paintnet plan --mesh`` with several files, a folder or a glob.

- :func:`expand_meshes` turns the ``--mesh`` arguments into the list of parts: each argument in
  the order given, a folder's mesh files (OBJ, PLY, STL, STEP; not its sub-folders) and a glob's
  matches (``**`` reaches into sub-folders) sorted by path, every file once (the first place it
  was named);
- :func:`part_names` gives each part its output folder ``OUT/<stem>/``, stems named twice made
  unique by input order (``part``, ``part-2``, ...);
- :func:`plan_catalogue` plans one part per task (:func:`paintnet.parallel.run_tasks`: this
  process, local processes or Ray), writes each finished part's folder (built as a hidden sibling
  and renamed into place: a folder is complete or absent) and ``OUT/summary.csv`` +
  ``OUT/summary.md``, one row per part in input order, and returns the rows.

A part's task plans into a private temporary folder and hands its files back as bytes, so every
backend writes the same bytes and a Ray cluster needs no shared storage for the outputs. The
files do not depend on the run: the wall-clock seconds per stage, which a single part's
``plan.json`` and ``report.html`` record, are left out of a catalogue's part files (``plan.json``
``"seconds": null``) and go to the summary instead (``seconds`` per part, ``seconds_<stage>``).
A part that fails (unreadable, empty or NaN mesh, no paintable surface, a worker that died) is a
row with its one-line error and leaves no folder; the others go on.
"""

from __future__ import annotations

import csv
import glob
import io
import os
import shutil
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from paintnet.errors import InputError
from paintnet.io.atomic import atomic_write_text
from paintnet.io.mesh import MESH_SUFFIXES
from paintnet.parallel import Backend, one_line, run_tasks

GLOB_CHARS = "*?["
SUMMARY_FILES = ("summary.csv", "summary.md")

PartTask = Callable[[str, Path], tuple[dict[str, Any], dict[str, float]]]
"""``task(mesh, out_dir) -> (plan.json payload, seconds per stage)``: plans one part into
``out_dir``; picklable (a module-level function or a partial of one)."""


def _is_glob(spec: str) -> bool:
    return any(c in spec for c in GLOB_CHARS) and not Path(spec).exists()


def is_catalogue(specs: Sequence[str]) -> bool:
    """Several ``--mesh`` arguments, a folder or a glob: the catalogue layout (one folder per
    part and a summary); one file: the single-part layout (its files straight into ``--out``)."""
    return len(specs) != 1 or Path(specs[0]).is_dir() or _is_glob(specs[0])


def _mesh_files(paths: Sequence[str]) -> list[Path]:
    out = [Path(p) for p in paths if Path(p).is_file() and Path(p).suffix.lower() in MESH_SUFFIXES]
    return sorted(out, key=lambda p: str(p))


def expand_meshes(specs: Sequence[str]) -> list[Path]:
    """The parts named by ``specs`` (files, folders, globs), in order, each file once.

    A file is taken as given (a missing or unreadable one becomes that part's error row); a
    folder or glob that holds no mesh file is refused, before anything is written."""
    parts: list[Path] = []
    seen: set[Path] = set()
    for spec in specs:
        p = Path(spec)
        if p.is_dir():
            found = _mesh_files([str(c) for c in p.iterdir()])
            if not found:
                raise InputError(f"the folder holds no mesh file ({', '.join(MESH_SUFFIXES)})", p)
        elif _is_glob(spec):
            found = _mesh_files(glob.glob(spec, recursive=True))
            if not found:
                raise InputError(
                    f"no mesh file ({', '.join(MESH_SUFFIXES)}) matches the glob", spec
                )
        else:
            found = [p]
        for f in found:
            key = f.resolve()
            if key not in seen:
                seen.add(key)
                parts.append(f)
    if not parts:
        raise InputError("--mesh names no part")
    return parts


def part_names(meshes: Sequence[Path]) -> list[str]:
    """One output folder name per part: its file stem; a stem met again gets ``-2``, ``-3``...
    (by input order, skipping names already taken), so names are unique and reproducible."""
    taken = {m.stem for m in meshes}
    used: set[str] = set()
    names = []
    for m in meshes:
        name = m.stem if m.stem not in used else None
        k = 2
        while name is None:
            cand = f"{m.stem}-{k}"
            if cand not in used and cand not in taken:
                name = cand
            k += 1
        used.add(name)
        names.append(name)
    return names


@dataclass
class PartRow:
    """One row of the summary: a part, its figures or its error, and its seconds."""

    index: int
    part: str
    mesh: str
    seconds: float | None = None
    figures: dict[str, Any] = field(default_factory=dict)
    stage_seconds: dict[str, float] = field(default_factory=dict)
    error: str | None = None

    @property
    def ok(self) -> bool:
        return self.error is None


@dataclass
class _Done:
    """What a part's task hands back: its files (path in its folder -> bytes) and figures."""

    files: dict[str, bytes]
    figures: dict[str, Any]
    stage_seconds: dict[str, float]
    seconds: float


FIGURES = (
    ("strokes", ("final", "strokes")),
    ("added_passes", ("added_passes",)),
    ("paintable_above_target_percent", ("final", "paintable_above_target_percent")),
    ("area_above_target_percent", ("final", "area_above_target_percent")),
    ("film_cv", ("final", "film_cv")),
    ("mean_film_um", ("final", "mean_film_um")),
    ("overspray_percent", ("final", "overspray_percent")),
    ("spray_time_s", ("final", "spray_time_s")),
    ("cycle_time_s", ("final", "cycle_time_s")),
    ("raster_paintable_above_target_percent", ("raster", "paintable_above_target_percent")),
    ("raster_cycle_time_s", ("raster", "cycle_time_s")),
)
"""Summary column -> where it is in ``plan.json``."""


def figures_of(payload: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for col, keys in FIGURES:
        v: Any = payload
        for k in keys:
            v = v.get(k) if isinstance(v, dict) else None
        out[col] = v
    return out


def _plan_part(task: PartTask, mesh: str) -> _Done:
    """One part's task (any backend): plan into a private folder, read the files back."""
    t0 = time.perf_counter()
    tmp = Path(tempfile.mkdtemp(prefix="paintnet-part-"))
    try:
        out = tmp / "plan"
        payload, stage_seconds = task(mesh, out)
        files = {
            str(f.relative_to(out)): f.read_bytes() for f in sorted(out.rglob("*")) if f.is_file()
        }
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return _Done(files, figures_of(payload), dict(stage_seconds), time.perf_counter() - t0)


def _run_job(job: tuple[PartTask, str]) -> _Done:
    return _plan_part(*job)


def write_part_folder(out: Path, name: str, files: dict[str, bytes]) -> None:
    """``out/name/`` with exactly ``files``: built as a hidden sibling, then renamed into place
    (an older folder of that name is replaced)."""
    out.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{name}.", suffix=".tmp", dir=out))
    try:
        for rel, data in files.items():
            f = tmp / rel
            f.parent.mkdir(parents=True, exist_ok=True)
            f.write_bytes(data)
        final = out / name
        if final.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{name}.", suffix=".old", dir=out))
            os.rename(final, old / name)
            os.rename(tmp, final)
            shutil.rmtree(old)
        else:
            os.rename(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def remove_part_folder(out: Path, name: str) -> None:
    """A failed part leaves no folder: an older plan of that name would contradict its row."""
    d = out / name
    if d.is_dir() and (d / "plan.json").is_file():
        shutil.rmtree(d)


def plan_catalogue(
    meshes: Sequence[Path],
    out: str | Path,
    task: PartTask,
    backend: Backend | None = None,
    progress: Callable[[str], None] | None = None,
) -> list[PartRow]:
    """Plan every part of ``meshes`` (:func:`expand_meshes`) into ``out/<name>/`` with ``task``
    on ``backend``; write ``out/summary.csv`` and ``out/summary.md``; return the rows in input
    order. ``progress`` gets one line per finished part."""
    backend = backend or Backend()
    out = Path(out)
    names = part_names(meshes)
    rows = [PartRow(i, n, str(m)) for i, (n, m) in enumerate(zip(names, meshes, strict=True))]
    jobs = [(task, str(m)) for m in meshes]
    t0 = time.perf_counter()
    for k, (i, done, error) in enumerate(run_tasks(_run_job, jobs, backend), start=1):
        row = rows[i]
        if done is not None:
            row.seconds, row.figures, row.stage_seconds = (
                done.seconds, done.figures, done.stage_seconds,
            )  # fmt: skip
            try:
                write_part_folder(out, row.part, done.files)
            except OSError as e:
                error = f"{out / row.part}: cannot write the plan ({one_line(e)})"
        if error is not None:
            row.error = error
            remove_part_folder(out, row.part)
        if progress is not None:
            progress(progress_line(row, k, len(rows)))
    wall_s = time.perf_counter() - t0
    write_summary(out, rows, backend, wall_s)
    return rows


def progress_line(row: PartRow, k: int, n: int) -> str:
    w = len(str(n))
    head = f"[{k:{w}d}/{n}] {row.part}"
    if row.error is not None:
        return f"{head}: FAILED: {row.error}"
    f = row.figures
    return (
        f"{head}: {row.seconds:.1f} s, {f['paintable_above_target_percent']:.2f} % of the "
        f"paintable area at target, {f['strokes']} strokes, cycle {f['cycle_time_s']:.1f} s"
    )


def _stage_columns(rows: Sequence[PartRow]) -> list[str]:
    cols: list[str] = []
    for r in rows:
        cols += [s for s in r.stage_seconds if s not in cols]
    return cols


def summary_table(rows: Sequence[PartRow]) -> tuple[list[str], list[list[Any]]]:
    """The summary's columns and rows (input order): part, mesh, status, figures, seconds,
    seconds per stage, error."""
    stages = _stage_columns(rows)
    header = ["part", "mesh", "status", *(c for c, _ in FIGURES), "seconds"]
    header += [f"seconds_{s}" for s in stages] + ["error"]
    body = []
    for r in sorted(rows, key=lambda r: r.index):
        figs = [r.figures.get(c) for c, _ in FIGURES]
        st = [r.stage_seconds.get(s) for s in stages]
        status = "ok" if r.ok else "failed"
        body.append([r.part, r.mesh, status, *figs, r.seconds, *st, r.error or ""])
    return header, body


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def write_summary(out: Path, rows: Sequence[PartRow], backend: Backend, wall_s: float) -> None:
    """``summary.csv`` (every figure, full precision) and ``summary.md`` (a readable table)."""
    header, body = summary_table(rows)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for r in body:
        w.writerow(["" if v is None else v for v in r])
    atomic_write_text(out / "summary.csv", buf.getvalue())
    failed = sum(not r.ok for r in rows)
    md_cols = ["part", "status", "paintable_above_target_percent", "film_cv", "strokes",
               "added_passes", "cycle_time_s", "seconds", "error"]  # fmt: skip
    idx = [header.index(c) for c in md_cols]
    titles = ["part", "status", "paintable at target (%)", "film CV", "strokes", "added",
              "cycle (s)", "seconds", "error"]  # fmt: skip
    lines = [
        "# paintnet plan: catalogue summary",
        "",
        f"{len(rows) - failed} of {len(rows)} parts planned, {failed} failed; on "
        f"{backend.describe()}, {wall_s:.1f} s wall. Every figure: `summary.csv`; each part's "
        "plan: `<part>/plan.json`.",
        "",
        "| " + " | ".join(titles) + " |",
        "|" + "---|" * len(titles),
    ]
    for r in body:
        cells = [_cell(r[i]).replace("|", "\\|") for i in idx]
        lines.append("| " + " | ".join(cells) + " |")
    atomic_write_text(out / "summary.md", "\n".join(lines) + "\n")
