"""The generator's record of a dataset root: ``ROOT/paintnet_generate.json``.

The PaintNet format stores poses without time: the real dataset records one every 4 ms
(:data:`paintnet.conventions.SAMPLE_DT_S`), and nothing in its files says so. ``paintnet
generate --dt-s`` can record at another interval, so it writes this small sidecar next to the
category folders (the PaintNet files themselves stay exactly PaintNet's)::

    {
      "format": 1,
      "generator": "paintnet 0.1.0",
      "dt_s": 0.016,
      "categories": {"cuboids": {"samples": 1064, "seed": 0, "generator": "paintnet 0.1.0"}}
    }

One root has one interval (``dt_s``, seconds between consecutive poses of every program the
record lists); generating another category into it merges its entry and refuses another
interval. A category the record does not list (a real PaintNet folder, or one generated before
the record existed) is read as PaintNet's 4 ms; a root without the file is all 4 ms.
:func:`recorded_sample_dt_s` is what the dataset reads.
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from paintnet.conventions import SAMPLE_DT_S
from paintnet.errors import InputError
from paintnet.io.atomic import atomic_write_text
from paintnet.io.layout import is_category_folder

log = logging.getLogger(__name__)

GENERATE_RECORD = "paintnet_generate.json"
"""The sidecar's file name at a dataset root."""
RECORD_FORMAT = 1


@dataclass(frozen=True)
class GeneratedCategory:
    """One generated category folder: how many samples, from which seed, by which version."""

    samples: int
    seed: int
    generator: str


@dataclass(frozen=True)
class GenerateRecord:
    """The whole sidecar: the root's pose interval and its generated categories."""

    dt_s: float
    categories: dict[str, GeneratedCategory] = field(default_factory=dict)
    generator: str = ""
    """Version that wrote the file last."""

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": RECORD_FORMAT,
            "generator": self.generator,
            "dt_s": self.dt_s,
            "categories": {
                c: {"samples": e.samples, "seed": e.seed, "generator": e.generator}
                for c, e in sorted(self.categories.items())
            },
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1) + "\n"


def generator_version() -> str:
    from paintnet import __version__

    return f"paintnet {__version__}"


def record_path(root: str | Path) -> Path:
    return Path(root) / GENERATE_RECORD


def parse_record(d: Any, path: str | Path) -> GenerateRecord:
    """A :class:`GenerateRecord` from the file's JSON value (one-line errors naming ``path``)."""
    if not isinstance(d, dict):
        raise InputError("generator record must be a JSON object", path)
    if d.get("format") != RECORD_FORMAT:
        raise InputError(f"unknown generator record format {d.get('format')!r}", path)
    dt = d.get("dt_s")
    if isinstance(dt, bool) or not isinstance(dt, int | float) or not math.isfinite(dt) or dt <= 0:
        raise InputError(f"dt_s must be a positive number of seconds, got {dt!r}", path)
    cats = d.get("categories")
    if not isinstance(cats, dict):
        raise InputError("categories must be a JSON object", path)
    entries = {}
    for c, e in cats.items():
        ok = isinstance(e, dict) and all(
            isinstance(e.get(k), int) and not isinstance(e.get(k), bool)
            for k in ("samples", "seed")
        )
        if not ok:
            raise InputError(f"category {c!r} needs integer samples and seed", path)
        entries[str(c)] = GeneratedCategory(
            int(e["samples"]), int(e["seed"]), str(e.get("generator", ""))
        )
    return GenerateRecord(float(dt), entries, str(d.get("generator", "")))


def read_generate_record(root: str | Path) -> GenerateRecord | None:
    """The record of ``root``, or None when it has none (a real PaintNet root)."""
    path = record_path(root)
    if not path.is_file():
        return None
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as e:
        raise InputError(f"not valid JSON ({e.msg})", path, e.lineno) from None
    except OSError as e:
        raise InputError(f"cannot read the generator record ({e.strerror})", path) from None
    return parse_record(d, path)


def _present(root: Path, record: GenerateRecord, but: str) -> list[str]:
    """Categories of ``record`` other than ``but`` whose folders are still in ``root``."""
    return [c for c in sorted(record.categories) if c != but and is_category_folder(root / c)]


def check_generate_dt(root: str | Path, category: str, dt_s: float) -> None:
    """Refuse to generate ``category`` at ``dt_s`` into ``root`` when its record lists another
    category (still on disk) recorded at another interval. Call before writing anything."""
    record = read_generate_record(root)
    if record is None or math.isclose(record.dt_s, dt_s, rel_tol=1e-9, abs_tol=0.0):
        return
    others = _present(Path(root), record, category)
    if others:
        raise InputError(
            f"this root's programs ({', '.join(others)}) are recorded every "
            f"{record.dt_s * 1000:g} ms; generating {category} at {dt_s * 1000:g} ms would mix "
            f"intervals (use --dt-s {record.dt_s:g} or another --out)",
            record_path(root),
        )


def add_generated_category(
    root: str | Path, category: str, samples: int, seed: int, dt_s: float
) -> GenerateRecord:
    """Merge ``category``'s entry into ``root``'s record (created when absent) and write it
    atomically; entries whose folders are gone are dropped. Raises like
    :func:`check_generate_dt` on a conflicting interval."""
    root = Path(root)
    check_generate_dt(root, category, dt_s)
    old = read_generate_record(root)
    kept = {} if old is None else {c: old.categories[c] for c in _present(root, old, category)}
    version = generator_version()
    kept[category] = GeneratedCategory(int(samples), int(seed), version)
    unrecorded = sorted(
        c.name
        for c in root.iterdir()
        if c.is_dir() and c.name not in kept and is_category_folder(c)
    )
    if unrecorded and not math.isclose(dt_s, SAMPLE_DT_S):
        log.warning(
            "%s also holds %s, which %s does not list: read as PaintNet's %g ms, not %g ms",
            root,
            ", ".join(unrecorded),
            GENERATE_RECORD,
            SAMPLE_DT_S * 1000,
            dt_s * 1000,
        )
    record = GenerateRecord(float(dt_s), kept, version)
    atomic_write_text(record_path(root), record.to_json())
    return record


def recorded_sample_dt_s(root: str | Path, categories: Iterable[str]) -> tuple[float, Path] | None:
    """Seconds between recorded poses of ``categories`` in ``root`` and the record that says so;
    None when ``root`` has no record (PaintNet's 4 ms applies). A category the record does not
    list counts as 4 ms; categories at different intervals are an :class:`InputError` naming the
    record (they cannot share one ``sample_dt_s``)."""
    record = read_generate_record(root)
    if record is None:
        return None
    path = record_path(root)
    per_cat = {c: record.dt_s if c in record.categories else SAMPLE_DT_S for c in categories}
    values = sorted(set(per_cat.values()))
    if len(values) > 1:
        listed = [c for c in per_cat if c in record.categories]
        unlisted = [c for c in per_cat if c not in record.categories]
        raise InputError(
            f"the chosen categories are recorded at different intervals: {', '.join(listed)} "
            f"every {record.dt_s * 1000:g} ms (this record), {', '.join(unlisted)} every "
            f"{SAMPLE_DT_S * 1000:g} ms (not listed: PaintNet's); train them apart or "
            "regenerate at one --dt-s",
            path,
        )
    return (values[0] if values else record.dt_s), path


def recorded_dt_s_of_trajectory(path: str | Path) -> tuple[float, Path] | None:
    """The recorded interval of a sample's ``trajectory.txt`` inside a generated dataset
    (``ROOT/<category>/<name>/trajectory.txt`` whose root's record lists the category) and the
    record; None for any other file (PaintNet's 4 ms is then the caller's default)."""
    p = Path(path).resolve()
    if len(p.parents) < 3 or not is_category_folder(p.parents[1]):
        return None
    root, category = p.parents[2], p.parents[1].name
    record = read_generate_record(root)
    if record is None or category not in record.categories:
        return None
    return record.dt_s, record_path(root)
