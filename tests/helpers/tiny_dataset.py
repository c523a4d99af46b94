"""A tiny PaintNet-layout dataset of boxes with raster strokes, generated in the test itself.

Small enough for a training test on 2 CPU cores: a few boxes, a few hundred poses each, written as
``ROOT/<category>/<name>/<name>.obj`` + ``trajectory.txt`` with ``train_split.json`` and
``test_split.json`` (the layout of :mod:`paintnet.io.layout`).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import trimesh

from paintnet.io.trajectory import write_trajectory
from paintnet.program import Program


def box_program(extents_mm: np.ndarray, passes: int = 3, poses_per_pass: int = 20) -> Program:
    """Raster strokes on the top (+z) and front (+y) faces of a box centred at the origin."""
    ex, ey, ez = (float(v) for v in extents_mm)
    strokes = []
    # Top face: passes along x, spread in y, gun pointing down.
    rows = []
    for k, y in enumerate(np.linspace(-0.35 * ey, 0.35 * ey, passes)):
        xs = np.linspace(-0.45 * ex, 0.45 * ex, poses_per_pass)[:: (-1 if k % 2 else 1)]
        p = np.stack([xs, np.full_like(xs, y), np.full_like(xs, ez / 2)], axis=1)
        rows.append(np.concatenate([p, np.tile([0.0, 0.0, -1.0], (len(xs), 1))], axis=1))
    strokes.append(np.concatenate(rows))
    # Front face: passes along x, spread in z, gun pointing towards -y.
    rows = []
    for k, z in enumerate(np.linspace(-0.35 * ez, 0.35 * ez, passes)):
        xs = np.linspace(-0.45 * ex, 0.45 * ex, poses_per_pass)[:: (-1 if k % 2 else 1)]
        p = np.stack([xs, np.full_like(xs, ey / 2), np.full_like(xs, z)], axis=1)
        rows.append(np.concatenate([p, np.tile([0.0, -1.0, 0.0], (len(xs), 1))], axis=1))
    strokes.append(np.concatenate(rows))
    return Program.from_strokes(strokes)


def write_box_dataset(
    root: str | Path,
    category: str = "boxes",
    n_train: int = 8,
    n_test: int = 2,
    seed: int = 0,
    offset_mm: float = 0.0,
) -> Path:
    """Write ``n_train + n_test`` boxes (extents 400–900 mm) under ``root/category``.

    ``offset_mm`` translates every part (and its program), so tests can check that predictions
    come back in the part's own frame. Returns the dataset root.
    """
    rng = np.random.default_rng(seed)
    root = Path(root)
    cat = root / category
    names = []
    for i in range(n_train + n_test):
        ext = rng.uniform(400, 900, size=3)
        shift = np.array([offset_mm, -0.5 * offset_mm, 0.25 * offset_mm])
        name = f"{category}_{i:03d}"
        d = cat / name
        d.mkdir(parents=True, exist_ok=True)
        mesh = trimesh.creation.box(extents=ext)
        mesh.apply_translation(shift)
        mesh.export(d / f"{name}.obj")
        prog = box_program(ext)
        poses = prog.poses.copy()
        poses[:, :3] += shift
        write_trajectory(d / "trajectory.txt", prog.with_poses(poses))
        names.append(name)
    (cat / "train_split.json").write_text(json.dumps(names[:n_train]))
    (cat / "test_split.json").write_text(json.dumps(names[n_train:]))
    return root
