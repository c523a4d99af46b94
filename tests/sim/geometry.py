"""Small generated parts and programs for the simulator tests."""

from __future__ import annotations

import numpy as np

from paintnet.program import Program


def plate(
    half_mm: float,
    step_mm: float,
    z_mm: float = 0.0,
    up: bool = True,
    x0: float = 0.0,
    half_y_mm: float | None = None,
):
    """Grid plate centred at (x0, 0, z), normal +z (``up``) or -z, as (V, F)."""
    hy = half_mm if half_y_mm is None else half_y_mm
    nx = int(round(2 * half_mm / step_mm)) + 1
    ny = int(round(2 * hy / step_mm)) + 1
    X, Y = np.meshgrid(
        np.linspace(-half_mm, half_mm, nx) + x0, np.linspace(-hy, hy, ny), indexing="ij"
    )
    v = np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, z_mm)])
    idx = np.arange(nx * ny).reshape(nx, ny)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    f = np.concatenate(
        [
            np.column_stack([a.ravel(), b.ravel(), c.ravel()]),
            np.column_stack([a.ravel(), c.ravel(), d.ravel()]),
        ]
    )
    if not up:
        f = f[:, ::-1]
    return v, f


def join(*meshes):
    vs, fs, off = [], [], 0
    for v, f in meshes:
        vs.append(v)
        fs.append(f + off)
        off += len(v)
    return np.concatenate(vs), np.concatenate(fs)


def single_pose(p, d) -> Program:
    d = np.asarray(d, float)
    return Program.from_strokes([np.concatenate([p, d / np.linalg.norm(d)])[None]])


def line_stroke(x0, x1, y, n, z=0.0, d=(0, 0, -1)) -> np.ndarray:
    s = np.zeros((n, 6))
    s[:, 0] = np.linspace(x0, x1, n)
    s[:, 1] = y
    s[:, 2] = z
    s[:, 3:] = np.asarray(d, float) / np.linalg.norm(d)
    return s
