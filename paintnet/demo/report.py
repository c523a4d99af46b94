"""The demo's report: a Markdown file and a self-contained HTML page (images inlined as base64,
and the interactive 3-D view of one held-out part).

Formatting: it receives the numbers and the image paths and writes text; nothing here
computes a metric. :func:`part_view` builds the view's data (:mod:`paintnet.viz.view3d`) from
the files the demo's stages wrote for a part.
"""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass, field
from pathlib import Path

from paintnet.io.atomic import atomic_write_text


@dataclass
class PartRow:
    """One held-out part's numbers (PC in %, areas in % of the part's surface)."""

    name: str
    pcd: float
    pc_segments: float
    pc_joined: float
    pc_raster: float
    painted_joined: float
    """Area share with any film, joined predicted strokes."""
    target_joined: float
    """Area share with film ≥ the simulator's target thickness, joined predicted strokes."""
    target_raster: float
    expert_strokes: int
    predicted_segments: int
    joined_strokes: int
    raster_strokes: int
    pc_segments_constant_speed: float = float("nan")
    """PC with every program at the constant gun speed (``pc_*`` above: per-pose timing)."""
    pc_joined_constant_speed: float = float("nan")
    pc_raster_constant_speed: float = float("nan")
    seconds_per_pose: float | None = None
    """The run's per-pose timing (None: the run predates it, all PC at constant speed)."""
    pcd_shipped: float | None = None
    """The shipped default model on the same part, scored as the demo's (None: none installed):
    PCD in the demo run's normalisation, PC and area at target of its joined, paced strokes."""
    pc_joined_shipped: float | None = None
    target_joined_shipped: float | None = None
    joined_strokes_shipped: int | None = None


@dataclass
class Report:
    title: str
    summary: list[str]
    rows: list[PartRow]
    images: list[tuple[str, Path]] = field(default_factory=list)
    """(caption, PNG path) pairs."""
    commands: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    view: dict | None = None
    """The interactive view's data (:func:`part_view`), drawn in report.html after the table."""
    view_caption: str = ""


_COLUMNS = (
    ("part", "name", "{}"),
    ("PCD ×10⁴ ↓", "pcd", "{:.1f}"),
    ("PC segments % per-pose", "pc_segments", "{:.1f}"),
    ("PC joined % per-pose", "pc_joined", "{:.1f}"),
    ("PC segments % const.", "pc_segments_constant_speed", "{:.1f}"),
    ("PC joined % const.", "pc_joined_constant_speed", "{:.1f}"),
    ("PC raster %", "pc_raster", "{:.1f}"),
    ("painted % (joined)", "painted_joined", "{:.1f}"),
    ("≥ target % (joined)", "target_joined", "{:.1f}"),
    ("≥ target % (raster)", "target_raster", "{:.1f}"),
    ("expert strokes", "expert_strokes", "{}"),
    ("pred. segments", "predicted_segments", "{}"),
    ("joined strokes", "joined_strokes", "{}"),
)
_SHIPPED_COLUMNS = (
    ("shipped model: PCD ×10⁴ ↓", "pcd_shipped", "{:.1f}"),
    ("shipped: PC joined % per-pose", "pc_joined_shipped", "{:.1f}"),
    ("shipped: ≥ target % (joined)", "target_joined_shipped", "{:.1f}"),
    ("shipped: joined strokes", "joined_strokes_shipped", "{}"),
)
"""Shown when the shipped model was scored on the same parts (every row has it)."""


def _columns(rows: list[PartRow]) -> tuple[tuple[str, str, str], ...]:
    if rows and all(r.pcd_shipped is not None for r in rows):
        return _COLUMNS + _SHIPPED_COLUMNS
    return _COLUMNS


def _mean_row(rows: list[PartRow]) -> list[str]:
    out = ["**mean**"]
    for _, attr, fmt in _columns(rows)[1:]:
        vals = [float(getattr(r, attr)) for r in rows]
        out.append(
            fmt.format(sum(vals) / len(vals)) if "{}" not in fmt else f"{sum(vals) / len(vals):.1f}"
        )
    return out


def _table_cells(rows: list[PartRow]) -> tuple[list[str], list[list[str]]]:
    columns = _columns(rows)
    header = [c[0] for c in columns]
    body = [[fmt.format(getattr(r, attr)) for _, attr, fmt in columns] for r in rows]
    if rows:
        body.append(_mean_row(rows))
    return header, body


def to_markdown(rep: Report, relative_to: Path) -> str:
    header, body = _table_cells(rep.rows)
    lines = [f"# {rep.title}", ""]
    lines += [f"- {s}" for s in rep.summary] + [""]
    lines.append("| " + " | ".join(header) + " |")
    lines.append("|" + "---|" * len(header))
    lines += ["| " + " | ".join(r) + " |" for r in body]
    lines.append("")
    for caption, path in rep.images:
        rel = Path(path).resolve().relative_to(relative_to.resolve())
        lines += [f"**{caption}**", "", f"![{caption}]({rel.as_posix()})", ""]
    if rep.notes:
        lines += ["## Notes", ""] + [f"- {n}" for n in rep.notes] + [""]
    if rep.commands:
        lines += ["## Go further", "", "```bash", *rep.commands, "```", ""]
    return "\n".join(lines)


def to_html(rep: Report) -> str:
    esc = html.escape
    header, body = _table_cells(rep.rows)
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'>",
        f"<title>{esc(rep.title)}</title>",
        "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em}"
        "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:4px 8px;text-align:right}"
        "td:first-child,th:first-child{text-align:left}img{max-width:100%;border:1px solid #eee}"
        "pre{background:#f5f5f5;padding:1em;overflow:auto}</style></head>"
        "<body data-status='loading'>",
        f"<h1>{esc(rep.title)}</h1><ul>",
        *[f"<li>{esc(s)}</li>" for s in rep.summary],
        "</ul><table><tr>",
        *[f"<th>{esc(h)}</th>" for h in header],
        "</tr>",
    ]
    for row in body:
        cells = [esc(c.replace("**", "")) for c in row]
        parts.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    parts.append("</table>")
    if rep.view is not None:
        from paintnet.viz.view3d import view_fragment

        parts.append(f"<h2>Interactive view</h2><p>{esc(rep.view_caption)}</p>")
        parts.append(view_fragment(rep.view))
    for caption, path in rep.images:
        data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
        parts.append(
            f"<h3>{esc(caption)}</h3><img alt='{esc(caption)}' src='data:image/png;base64,{data}'>"
        )
    if rep.notes:
        parts.append(
            "<h2>Notes</h2><ul>" + "".join(f"<li>{esc(n)}</li>" for n in rep.notes) + "</ul>"
        )
    if rep.commands:
        parts.append("<h2>Go further</h2><pre>" + esc("\n".join(rep.commands)) + "</pre>")
    parts.append("</body></html>")
    return "\n".join(parts)


def write_demo_report(rep: Report, out_dir: Path) -> tuple[Path, Path]:
    """Write ``report.md`` and ``report.html`` into ``out_dir`` (atomically)."""
    md, page = out_dir / "report.md", out_dir / "report.html"
    atomic_write_text(md, to_markdown(rep, out_dir))
    atomic_write_text(page, to_html(rep))
    return md, page


def part_view(part_dir: Path, mesh_path: Path, expert_path: Path, expert_dt_s: float) -> dict:
    """The view of one held-out part: the joined prediction laying its film along the program
    (its ``prediction.json`` timing), the raster baseline and the expert as layers with the
    films the demo simulated (``film_<kind>_um.npy``). The expert runs at its recording
    interval when the prediction is timed per pose, else at the constant gun speed, as the
    demo scored it."""
    import numpy as np

    from paintnet.io.mesh import load_mesh
    from paintnet.io.trajectory import read_trajectory
    from paintnet.program import Timing, read_timing
    from paintnet.sim import SprayParams, prepare_surface
    from paintnet.viz.view3d import Layer, build_view

    params = SprayParams()
    surface = prepare_surface(load_mesh(mesh_path), params)
    timing = read_timing(part_dir / "predicted" / "prediction.json")
    const = Timing.constant_speed(params.gun_speed_mm_s)
    expert_timing = Timing.per_pose(expert_dt_s) if timing.rule == "per-pose" else const

    def film(kind: str) -> np.ndarray | None:
        f = part_dir / f"film_{kind}_um.npy"
        return np.load(f) if f.is_file() else None

    layers = [
        Layer(
            "joined prediction",
            read_trajectory(part_dir / "predicted" / "trajectory_joined.txt"),
            timing,
            film("joined"),
            play=True,
        ),
        Layer(
            "raster",
            read_trajectory(part_dir / "raster" / "trajectory.txt"),
            const,
            film("raster"),
            visible=False,
        ),
        Layer("expert", read_trajectory(expert_path), expert_timing, film("expert"), visible=False),
    ]
    return build_view(layers, surface=surface, params=params, title=part_dir.name)
