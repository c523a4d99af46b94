"""A slow, obvious fit of spray time against part area on the box dataset (tests only)."""

from __future__ import annotations

import math

import numpy as np

from paintnet.conventions import SAMPLE_DT_S
from paintnet.io.layout import list_samples
from paintnet.io.mesh import load_mesh
from paintnet.io.trajectory import read_trajectory


def slow_fit(root) -> tuple[float, float]:
    """(r, p) of log T = log(r · 1e6) + p · log(A / 1e6) by the normal equations, part by part:
    T the gun-on seconds counted pose by pose, A the box surface 2(ab + bc + ca)."""
    xs, ys = [], []
    for sp in list_samples(root, ["boxes"], "train"):
        si = read_trajectory(sp.trajectory).stroke_index
        spray = sum(SAMPLE_DT_S for i in range(1, len(si)) if si[i] == si[i - 1])
        a, b, c = np.ptp(load_mesh(sp.mesh, check_scale=False).vertices, axis=0)
        xs.append(math.log(2.0 * (a * b + b * c + c * a) / 1e6))
        ys.append(math.log(spray))
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    p = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)
    return math.exp(my - p * mx) / 1e6, p
