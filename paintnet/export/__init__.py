"""Exporters: a Program (mm) to files people and robots use.

``EXPORTERS`` maps a format name to ``writer(program, path, **options) -> list[Path]``:

========== ==================================================== =============================
format     files                                                options
========== ==================================================== =============================
paintnet   ``trajectory.txt`` (the dataset's own format)          —
csv        ``PATH`` poses (with ``t_s``) + ``<stem>_strokes.csv`` timing, gun_speed_mm_s, ...
json       ``PATH`` (timing, poses with ``t_s``, strokes)         timing, gun_speed_mm_s, ...
rapid      ``PATH`` ABB RAPID ``.mod``                            see :func:`~.rapid.format_rapid`
krl        ``<stem>.src`` + ``<stem>.dat`` KUKA KRL               see :func:`~.krl.format_krl`
========== ==================================================== =============================

Every writer but ``paintnet`` takes the program's :class:`~paintnet.program.Timing` as
``timing=`` (default: constant ``gun_speed_mm_s``) and writes it: per-pose times in the tables,
one speed per painting move in RAPID and KRL (:mod:`paintnet.export.timing`); gun-off moves run
at the timing's air speed. Gun-off moves are not in a Program; the robot writers add
approach/retract moves (``clearance_mm``, 0 to leave them out).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from paintnet.export.krl import write_krl
from paintnet.export.paintnet_format import write_paintnet
from paintnet.export.rapid import write_rapid
from paintnet.export.table import write_csv, write_json
from paintnet.program import Program

Exporter = Callable[..., list[Path]]

EXPORTERS: dict[str, Exporter] = {
    "paintnet": write_paintnet,
    "csv": write_csv,
    "json": write_json,
    "rapid": write_rapid,
    "krl": write_krl,
}

DEFAULT_FILE_NAMES: dict[str, str] = {
    "paintnet": "trajectory.txt",
    "csv": "program.csv",
    "json": "program.json",
    "rapid": "PaintNetProgram.mod",
    "krl": "PaintNetProgram.src",
}
"""File names :func:`export_programs` uses inside an output folder."""

_OPTIONS: dict[str, set[str]] = {
    "paintnet": set(),
    "csv": {"gun_speed_mm_s", "timing", "travel_speed_mm_s", "standoff_mm"},
    "json": {"gun_speed_mm_s", "timing", "travel_speed_mm_s", "standoff_mm"},
    "rapid": {
        "gun_speed_mm_s", "travel_speed_mm_s", "standoff_mm", "clearance_mm", "zone",
        "travel_zone", "tool", "wobj", "gun_signal", "tool_axis", "module_name", "timing",
        "gun_length_mm", "gun_angle_deg",
    },
    "krl": {
        "gun_speed_mm_s", "travel_speed_mm_s", "standoff_mm", "clearance_mm", "approx_mm",
        "tool_no", "base_no", "gun_output", "timing", "gun_length_mm", "gun_angle_deg",
    },
}  # fmt: skip


def export_program(program: Program, fmt: str, path: str | Path, **options: Any) -> list[Path]:
    """Write ``program`` in format ``fmt`` to ``path``; returns the files written.

    Options a format does not use are ignored, so one option set can serve every format.
    """
    if fmt not in EXPORTERS:
        raise ValueError(f"unknown export format {fmt!r}; expected one of {sorted(EXPORTERS)}")
    if program.num_poses == 0:
        raise ValueError("cannot export an empty program")
    used = {k: v for k, v in options.items() if k in _OPTIONS[fmt] and v is not None}
    return EXPORTERS[fmt](program, path, **used)


def planned_files(formats: Sequence[str], out: str | Path) -> list[Path]:
    """Every file :func:`export_program` (one format, ``out`` a file) or :func:`export_programs`
    (several, ``out`` a folder) would write, so a caller can check them before writing."""
    from paintnet.export.robot import identifier
    from paintnet.export.table import strokes_csv_path

    out = Path(out)
    paths = [out] if len(formats) == 1 else [out / DEFAULT_FILE_NAMES[f] for f in formats]
    files: list[Path] = []
    for f, p in zip(formats, paths):
        if f == "krl":
            name = identifier(p.stem, 24)
            files += [p.with_name(name + ".src"), p.with_name(name + ".dat")]
        else:
            files += [p, strokes_csv_path(p)] if f == "csv" else [p]
    return files


def export_programs(
    program: Program, out_dir: str | Path, formats: Sequence[str] = tuple(EXPORTERS), **options: Any
) -> list[Path]:
    """Write ``program`` in several formats into ``out_dir`` (names: ``DEFAULT_FILE_NAMES``)."""
    out: list[Path] = []
    for f in formats:
        out += export_program(program, f, Path(out_dir) / DEFAULT_FILE_NAMES[f], **options)
    return out


__all__ = ["DEFAULT_FILE_NAMES", "EXPORTERS", "export_program", "export_programs", "planned_files"]
