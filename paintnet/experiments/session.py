"""Setting up an experiment invocation: budget, data (given or generated), category folders.

``open_experiment`` is what the CLI calls; ``run_studies`` runs one or several studies in order
and records each study's wall time in ``OUT/<study>/timing.json`` (summed over invocations).
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from paintnet.conventions import CATEGORIES
from paintnet.experiments import STUDIES, study_module
from paintnet.experiments.budget import Budget
from paintnet.experiments.data import generate_synthetic, limited_view, resolve_categories
from paintnet.experiments.runner import Experiment
from paintnet.experiments.runs import StudyUnavailable
from paintnet.io.atomic import atomic_write_text, ensure_outside
from paintnet.io.layout import resolve_root

log = logging.getLogger(__name__)


def open_experiment(
    out_dir: str | Path,
    budget: Budget,
    data: str | Path | None = None,
    categories: Sequence[str] | None = None,
    device: str = "auto",
) -> Experiment:
    """The :class:`Experiment` for ``out_dir``; generates synthetic data there without ``data``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if data is None:
        cats = list(categories) if categories else list(CATEGORIES)
        source = generate_synthetic(
            out / "data", cats, budget.generate_train, budget.generate_test, budget.seed
        )
    else:
        source = resolve_root(data)
        ensure_outside(out, [source])
    folders = resolve_categories(source, categories)
    root = limited_view(
        out / "views" / "limited", source, list(folders.values()), budget.max_train, budget.max_test
    )
    atomic_write_text(out / "budget.json", json.dumps(budget.to_dict(), indent=2) + "\n")
    log.info(
        "experiment in %s: budget %s, data %s, categories %s", out, budget.name, source, folders
    )
    return Experiment(out_dir=out, budget=budget, data_root=root, folders=folders, device=device)


def study_timing(exp: Experiment, name: str) -> dict[str, Any] | None:
    """The wall-time record of study ``name`` in ``exp`` (``OUT/<name>/timing.json``)."""
    path = exp.out_dir / name / "timing.json"
    return json.loads(path.read_text(encoding="utf-8")) if path.is_file() else None


def run_studies(exp: Experiment, names: Sequence[str]) -> dict[str, Any]:
    """Run ``names`` (``["all"]`` = every study) and record their wall times.

    Each study keeps its own ``OUT/<name>/timing.json``, so studies run by concurrent
    invocations on one output folder never overwrite each other's record.
    """
    todo = list(STUDIES) if list(names) == ["all"] else list(names)
    mods = [study_module(n) for n in todo]
    results: dict[str, Any] = {}
    for name, mod in zip(todo, mods):
        t0 = time.perf_counter()
        try:
            results[name] = mod.run(exp)
        except StudyUnavailable as e:
            if len(todo) == 1:
                raise
            # e.g. the joint study on data without containers: run the other studies anyway.
            log.error("study %s skipped: %s", name, e)
            results[name] = {"skipped": str(e)}
            continue
        wall = time.perf_counter() - t0
        prev = study_timing(exp, name) or {}
        # Summed over invocations: an interrupted study resumed later counts both parts, and a
        # rerun that only reuses finished runs adds little.
        record = {
            "wall_s": wall + float(prev.get("wall_s", 0.0)),
            "last_wall_s": wall,
            "invocations": int(prev.get("invocations", 0)) + 1,
            "budget": exp.budget.name,
            "finished_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        }
        atomic_write_text(exp.out_dir / name / "timing.json", json.dumps(record, indent=2) + "\n")
        log.info("study %s finished in %.0f s -> %s", name, wall, exp.out_dir / name)
    write_summary(exp)
    return results


def write_summary(
    exp: Experiment, path: str | Path | None = None, images_dir: str | Path | None = None
) -> Path:
    """Every finished study's table and plots plus the wall times, as one Markdown file.

    Default: ``OUT/RESULTS.md`` linking the plots in place. With ``images_dir`` the plots are
    copied there as ``results_<study>_<plot>.png`` and linked relative to ``path`` (how
    ``docs/RESULTS.md`` is assembled).
    """
    import os
    import re
    import shutil

    from paintnet.experiments.results import machine_description

    out = Path(path) if path is not None else exp.out_dir / "RESULTS.md"
    timings = {n: t for n in STUDIES if (t := study_timing(exp, n)) is not None}
    threads = exp.budget.train.num_threads or "default"
    parts = [
        f"Machine: {machine_description()}; torch threads per run: {threads}. Data: "
        f"`{exp.data_root}` ({', '.join(f'{k}={v}' for k, v in exp.folders.items())}).\n",
        "| study | wall time (s) | invocations | finished (UTC) |",
        "|---|---|---|---|",
    ]
    for name in STUDIES:
        if name in timings:
            t = timings[name]
            parts.append(
                f"| {name} | {t['wall_s']:.0f} | {t.get('invocations', 1)} | {t['finished_utc']} |"
            )
    parts.append("")
    for name in STUDIES:
        md = exp.out_dir / name / "results.md"
        if not md.is_file():
            continue
        text = md.read_text(encoding="utf-8")

        def link(m: re.Match, name: str = name) -> str:
            src = exp.out_dir / name / m.group(2)
            if images_dir is None:
                target = src
            else:
                target = Path(images_dir) / f"results_{name.replace('-', '_')}_{m.group(2)}"
                target.parent.mkdir(parents=True, exist_ok=True)
                if src.is_file():
                    shutil.copyfile(src, target)
            return f"![{m.group(1)}]({os.path.relpath(target, out.parent)})"

        parts.append(re.sub(r"!\[([^\]]*)\]\(([^)/]+\.png)\)", link, text))
    atomic_write_text(out, "\n".join(parts) + "\n")
    return out
