"""Writing a study's results: one JSON file, one Markdown table, optional matplotlib figures.

Every study returns plain rows (dicts of numbers and strings); this module turns them into
``results.json`` (rows + budget + provenance), ``results.md`` (a table per section) and PNG plots.
matplotlib is optional and imported lazily, so a machine without it still gets JSON and Markdown.
"""

from __future__ import annotations

import json
import logging
import math
import platform
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from paintnet.io.atomic import atomic_write_text

log = logging.getLogger(__name__)


def machine_description() -> str:
    """One line naming the machine the numbers were measured on (CPU model, cores, GPU)."""
    import os

    import torch

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            cpu = next(ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name"))
    except (OSError, StopIteration):
        pass
    gpu = torch.cuda.get_device_name(0) if torch.cuda.is_available() else "no GPU"
    return f"{cpu}, {os.cpu_count()} CPU cores, {gpu}, torch {torch.__version__}"


def format_value(v: Any, digits: int = 2) -> str:
    """Numbers with fixed decimals, NaN/None as an em dash, everything else as ``str``."""
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "—"
        if abs(v) >= 1e5:
            return f"{v:.3g}"
        return f"{v:.{digits}f}"
    return str(v)


def markdown_table(
    rows: Sequence[dict[str, Any]], columns: Sequence[str], headers: Sequence[str] | None = None
) -> str:
    """A GitHub Markdown table of ``rows`` restricted to ``columns`` (missing cells: —)."""
    headers = list(headers) if headers is not None else list(columns)
    lines = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    for r in rows:
        lines.append("| " + " | ".join(format_value(r.get(c)) for c in columns) + " |")
    return "\n".join(lines) + "\n"


def pivot(
    rows: Sequence[dict[str, Any]], row_key: str, col_key: str, value: str
) -> tuple[list[dict[str, Any]], list[str]]:
    """Rows ``{row_key: r, <col>: value}`` for a paper-style table (method × category)."""
    order_r: list[Any] = []
    order_c: list[str] = []
    cells: dict[tuple[Any, str], Any] = {}
    for r in rows:
        rk, ck = r[row_key], str(r[col_key])
        if rk not in order_r:
            order_r.append(rk)
        if ck not in order_c:
            order_c.append(ck)
        cells[(rk, ck)] = r.get(value)
    out = [{row_key: rk, **{ck: cells.get((rk, ck)) for ck in order_c}} for rk in order_r]
    return out, order_c


def write_results(
    out_dir: str | Path,
    study: str,
    payload: dict[str, Any],
    markdown: str,
) -> Path:
    """Write ``results.json`` (payload + provenance) and ``results.md`` into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    doc = {
        "study": study,
        "written_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "machine": machine_description(),
        **payload,
    }
    atomic_write_text(out / "results.json", json.dumps(doc, indent=2, default=_json_default) + "\n")
    atomic_write_text(out / "results.md", markdown)
    log.info("wrote %s and %s", out / "results.json", out / "results.md")
    return out / "results.json"


def _json_default(o: Any) -> Any:
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def _pyplot() -> Any:
    from paintnet.viz.png import pyplot

    try:
        plt = pyplot()
    except ImportError:
        log.warning("matplotlib is not installed: skipping plots (pip install matplotlib)")
        return None
    return plt


def box_plot(
    path: str | Path,
    groups: dict[str, dict[str, list[float]]],
    ylabel: str,
    title: str,
) -> Path | None:
    """Side-by-side box plots: ``groups[x_label][series] = values`` (e.g. fraction -> method).

    Returns the PNG path, or ``None`` when matplotlib is missing.
    """
    plt = _pyplot()
    if plt is None:
        return None
    xs = list(groups)
    series = sorted({s for g in groups.values() for s in g})
    fig, ax = plt.subplots(figsize=(1.6 + 1.3 * len(xs), 3.4))
    width = 0.8 / max(1, len(series))
    colors = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728"]
    for k, s in enumerate(series):
        data = [groups[x].get(s, []) for x in xs]
        pos = [i + (k - (len(series) - 1) / 2) * width for i in range(len(xs))]
        keep = [(p, d) for p, d in zip(pos, data) if d]
        if not keep:
            continue
        bp = ax.boxplot(
            [d for _, d in keep],
            positions=[p for p, _ in keep],
            widths=width * 0.85,
            patch_artist=True,
            manage_ticks=False,
        )
        for patch in bp["boxes"]:
            patch.set_facecolor(colors[k % len(colors)])
            patch.set_alpha(0.6)
        ax.plot([], [], color=colors[k % len(colors)], lw=6, alpha=0.6, label=s)
    ax.set_xticks(range(len(xs)), xs)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    return _save(fig, plt, path)


def line_plot(
    path: str | Path,
    series: dict[str, list[tuple[float, float]]],
    xlabel: str,
    ylabel: str,
    title: str,
    logy: bool = False,
) -> Path | None:
    """One line per series of ``(x, y)`` points; returns the PNG path or ``None``."""
    plt = _pyplot()
    if plt is None:
        return None
    fig, ax = plt.subplots(figsize=(4.6, 3.4))
    for name, pts in series.items():
        pts = sorted(p for p in pts if p[1] is not None and not math.isnan(p[1]))
        if pts:
            ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o", label=name)
    if logy:
        ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return _save(fig, plt, path)


def _save(fig: Any, plt: Any, path: str | Path, dpi: int = 110) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".tmp.png")
    fig.savefig(tmp, dpi=dpi)
    plt.close(fig)
    tmp.replace(path)
    return path


def poses_plot(
    path: str | Path,
    panels: list[tuple[str, Any]],
    title: str,
) -> Path | None:
    """Side-by-side 3-D scatter plots of pose positions: ``panels = [(label, (N, ≥3) array)]``.

    The qualitative view of Table I (left): predicted poses of each method next to the expert's,
    all in the same axes limits. Returns the PNG path or ``None`` without matplotlib.
    """
    import numpy as np

    plt = _pyplot()
    if plt is None or not panels:
        return None
    allp = np.concatenate([np.asarray(p)[:, :3] for _, p in panels])
    lo, hi = np.percentile(allp, 1, axis=0), np.percentile(allp, 99, axis=0)
    fig = plt.figure(figsize=(2.6 * len(panels), 2.8))
    for k, (label, pts) in enumerate(panels):
        ax = fig.add_subplot(1, len(panels), k + 1, projection="3d")
        p = np.asarray(pts)[:, :3]
        p = p[:: max(1, len(p) // 800)]  # enough to see the structure; rendering is O(points)
        ax.scatter(p[:, 0], p[:, 1], p[:, 2], s=1.5, c=p[:, 2], cmap="viridis")
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_box_aspect(np.maximum(hi - lo, 1e-6))
        ax.set_title(label, fontsize=8)
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_zticks([])
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return _save(fig, plt, path, dpi=90)
