"""Tiny PaintNet-layout datasets built in code for the foundation tests."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import trimesh

from paintnet.io.trajectory import write_trajectory
from paintnet.program import Program


def box_raster_program(
    extents_mm: np.ndarray, passes: int = 4, poses_per_pass: int = 30
) -> Program:
    """One boustrophedon raster on the +z face of a centred box, gun pointing down (-z)."""
    ex, ey, ez = extents_mm
    strokes = []
    for face_sign in (1.0, -1.0):
        rows = []
        for k, y in enumerate(np.linspace(-ey / 2 * 0.8, ey / 2 * 0.8, passes)):
            xs = np.linspace(-ex / 2 * 0.9, ex / 2 * 0.9, poses_per_pass)
            if k % 2:
                xs = xs[::-1]
            p = np.stack([xs, np.full_like(xs, y), np.full_like(xs, face_sign * ez / 2)], axis=1)
            d = np.tile([0.0, 0.0, -face_sign], (len(xs), 1))
            rows.append(np.concatenate([p, d], axis=1))
        strokes.append(np.concatenate(rows))
    return Program.from_strokes(strokes)


def write_tiny_dataset(root: Path, category: str = "boxes", n: int = 5, seed: int = 0) -> Path:
    """Write ``n`` boxes with raster programs in the PaintNet layout; 80/20 split."""
    rng = np.random.default_rng(seed)
    cat = Path(root) / category
    names = []
    for i in range(n):
        ext = rng.uniform(400, 1200, size=3)
        name = f"box_{i:03d}"
        d = cat / name
        d.mkdir(parents=True)
        trimesh.creation.box(extents=ext).export(d / f"{name}.obj")
        write_trajectory(d / "trajectory.txt", box_raster_program(ext))
        names.append(name)
    n_train = max(1, int(round(0.8 * n)))
    (cat / "train_split.json").write_text(json.dumps(names[:n_train]))
    (cat / "test_split.json").write_text(json.dumps(names[n_train:]))
    return cat
