"""Validate and summarise what a path holds: a mesh, a trajectory, a sample, a category, a root.

Used by ``paintnet inspect`` so that a user can check a download before training on it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from paintnet.conventions import LAMBDA_POINTS, SAMPLE_DT_S
from paintnet.errors import InputError
from paintnet.geometry.normalize import max_vertex_distance_mm
from paintnet.io.generated import GENERATE_RECORD, read_generate_record
from paintnet.io.layout import SPLITS, read_split, sample_paths, split_file
from paintnet.io.mesh import CLOUD_SUFFIXES, MESH_SUFFIXES, load_mesh, load_point_cloud, mesh_report
from paintnet.io.trajectory import read_trajectory


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v)


def inspect_mesh(path: Path, mesh_options: dict | None = None) -> dict[str, Any]:
    mesh = load_mesh(path, **(mesh_options or {}))
    rep = mesh_report(mesh)
    meta = mesh.metadata["paintnet"]
    rep["read_in_units"] = meta["units"]
    rep["mesh_problems"] = meta["mesh_check"].problems or "none"
    rep["max_vertex_distance_mm"] = max_vertex_distance_mm(mesh.vertices)
    return {"kind": "mesh", "path": str(path), **rep}


def inspect_trajectory(path: Path, lambda_points: int = LAMBDA_POINTS) -> dict[str, Any]:
    prog = read_trajectory(path)
    lengths = prog.stroke_lengths
    xyz = prog.poses[:, :3]
    short = [int(i) for i, n in zip(prog.stroke_ids, lengths, strict=True) if n < lambda_points]
    return {
        "kind": "trajectory",
        "path": str(path),
        "poses": prog.num_poses,
        "strokes": prog.num_strokes,
        "stroke_ids": prog.stroke_ids.tolist(),
        "poses_per_stroke_min": int(lengths.min()),
        "poses_per_stroke_mean": float(lengths.mean()),
        "poses_per_stroke_max": int(lengths.max()),
        "bbox_min_mm": xyz.min(axis=0).tolist(),
        "bbox_max_mm": xyz.max(axis=0).tolist(),
        "path_length_mm": float(prog.stroke_path_lengths_mm().sum()),
        f"strokes_shorter_than_lambda{lambda_points}": short,
    }


def inspect_sample(folder: Path) -> dict[str, Any]:
    name = folder.name
    sp = sample_paths(folder.parent.parent, folder.parent.name, name)
    if not sp.mesh.is_file():
        raise InputError(f"sample folder has no {name}.obj", folder)
    if not sp.trajectory.is_file():
        raise InputError("sample folder has no trajectory.txt", folder)
    m = inspect_mesh(sp.mesh)
    t = inspect_trajectory(sp.trajectory)
    return {"kind": "sample", "path": str(folder), "name": name, "mesh": m, "trajectory": t}


def inspect_category(folder: Path, max_samples: int | None = None) -> dict[str, Any]:
    root, cat = folder.parent, folder.name
    out: dict[str, Any] = {"kind": "category", "path": str(folder), "category": cat}
    dists: list[float] = []
    strokes: list[int] = []
    poses: list[int] = []
    for split in SPLITS:
        names = read_split(root, cat, split)
        out[f"{split}_samples"] = len(names)
        todo = names if max_samples is None else names[:max_samples]
        for n in todo:
            sp = sample_paths(root, cat, n)
            mesh = load_mesh(sp.mesh, check_scale=False)
            prog = read_trajectory(sp.trajectory)
            strokes.append(prog.num_strokes)
            poses.append(prog.num_poses)
            if split == "train":
                dists.append(max_vertex_distance_mm(mesh.vertices))
    if dists:
        out["scale_factor_mm"] = float(np.mean(dists))
        out["scale_factor_note"] = "mean over train meshes of max vertex distance from the mean"
    if strokes:
        out["strokes_per_sample_mean"] = float(np.mean(strokes))
        out["strokes_per_sample_std"] = float(np.std(strokes))
        out["poses_per_sample_mean"] = float(np.mean(poses))
    if max_samples is not None:
        out["checked_samples_per_split"] = max_samples
    return out


def inspect_path(
    path: str | Path, max_samples: int | None = None, mesh_options: dict | None = None
) -> dict[str, Any]:
    """Dispatch on what ``path`` is; raises :class:`InputError` when it is none of them.

    ``mesh_options`` (``units``, ``strict``) apply to a mesh or point-cloud file."""
    opts = mesh_options or {}
    p = Path(path)
    if not p.exists():
        raise InputError("path does not exist", p)
    if p.is_file():
        suffix = p.suffix.lower()
        if p.name.endswith(".txt") and p.name.startswith("trajectory"):
            return inspect_trajectory(p)
        if suffix in MESH_SUFFIXES:
            return inspect_mesh(p, opts)
        if suffix in CLOUD_SUFFIXES:
            pts = load_point_cloud(p, units=opts.get("units", "mm"))
            return {
                "kind": "point cloud",
                "path": str(p),
                "points": len(pts),
                "bbox_min_mm": pts.min(axis=0).tolist(),
                "bbox_max_mm": pts.max(axis=0).tolist(),
            }
        raise InputError("not a mesh, point cloud or trajectory file", p)
    if (p / "trajectory.txt").is_file() or (p / f"{p.name}.obj").is_file():
        return inspect_sample(p)
    if (
        split_file(p.parent, p.name, "train").is_file()
        or split_file(p.parent, p.name, "test").is_file()
    ):
        return inspect_category(p, max_samples)
    cats = sorted(c.name for c in p.iterdir() if c.is_dir() and (c / "train_split.json").is_file())
    if cats:
        record = read_generate_record(p)
        return {
            "kind": "dataset root",
            "path": str(p),
            # seconds between recorded poses: the generator's record, else PaintNet's 4 ms
            "pose_interval_s": SAMPLE_DT_S if record is None else record.dt_s,
            "pose_interval_from": GENERATE_RECORD if record is not None else "PaintNet default",
            "categories": [inspect_category(p / c, max_samples) for c in cats],
        }
    raise InputError("not a mesh, trajectory, sample folder, category folder or dataset root", p)


def format_report(rep: dict[str, Any], indent: int = 0) -> str:
    """Human-readable ``key: value`` lines (nested reports indented)."""
    pad = "  " * indent
    lines = []
    for k, v in rep.items():
        if isinstance(v, dict):
            lines.append(f"{pad}{k}:")
            lines.append(format_report(v, indent + 1))
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            for item in v:
                lines.append(format_report(item, indent + 1))
        else:
            if isinstance(v, list) and len(v) > 12:
                v = [*v[:12], f"... ({len(v)} in all)"]
            lines.append(f"{pad}{k}: {_fmt(v)}")
    return "\n".join(lines)


def report_json(rep: dict[str, Any]) -> str:
    return json.dumps(rep, indent=2)
