"""Display reduction of large meshes, and the ``paintnet view`` HTML page.

The interactive page itself is :mod:`paintnet.viz.view3d` (three.js, vendored and inlined: one
file, no network). This module keeps what the viewer and the PNG pictures share: reducing a big
mesh for display by vertex clustering (:func:`display_clusters`, :func:`decimate_for_display`),
and :func:`write_html`, the one-program page of ``paintnet view``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from paintnet.program import Program

DEFAULT_MAX_FACES = 40000


@dataclass(frozen=True)
class Clusters:
    """A display reduction: every source vertex's cluster, the reduced faces and positions."""

    cluster: np.ndarray
    """``(V,)`` index of the display vertex each source vertex merges into."""
    faces: np.ndarray
    """``(F', 3)`` faces over display vertices (degenerate and duplicate faces dropped)."""
    vertices: np.ndarray
    """``(V', 3)`` mean position of each cluster."""

    @property
    def num_vertices(self) -> int:
        return len(self.vertices)

    def mean(self, values: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
        """Per display vertex: the (``weights``-weighted) mean of its source vertices' values."""
        x = np.asarray(values, dtype=np.float64)
        w = np.ones(len(self.cluster)) if weights is None else np.asarray(weights, np.float64)
        n = self.num_vertices
        den = np.bincount(self.cluster, w, minlength=n)
        den = np.where(den > 0, den, 1.0).reshape((-1,) + (1,) * (x.ndim - 1))
        out = np.zeros((n,) + x.shape[1:])
        np.add.at(out, self.cluster, x * w.reshape((-1,) + (1,) * (x.ndim - 1)))
        return out / den

    def total(self, weights: np.ndarray) -> np.ndarray:
        """Per display vertex: the sum of its source vertices' ``weights`` (e.g. areas)."""
        return np.bincount(
            self.cluster, np.asarray(weights, np.float64), minlength=self.num_vertices
        )


def display_clusters(
    vertices: np.ndarray, faces: np.ndarray, max_faces: int = DEFAULT_MAX_FACES
) -> Clusters:
    """Vertex clustering to at most ~``max_faces`` faces (for display only).

    Vertices are snapped to a grid (coarsened until few enough faces survive) and each cell's
    vertices merge into their mean. Meshes already small keep every vertex and face.
    """
    v = np.asarray(vertices, dtype=float)
    f = np.asarray(faces, dtype=np.int64)
    if len(f) <= max_faces:
        return Clusters(np.arange(len(v)), f, v)
    extent = float(np.ptp(v, axis=0).max()) or 1.0
    cell = extent / np.sqrt(max_faces / 2.0)
    for _ in range(30):
        key = np.floor((v - v.min(axis=0)) / cell).astype(np.int64)
        _, cluster = np.unique(key, axis=0, return_inverse=True)
        cluster = cluster.reshape(-1)
        nf = cluster[f]
        ok = (nf[:, 0] != nf[:, 1]) & (nf[:, 1] != nf[:, 2]) & (nf[:, 0] != nf[:, 2])
        nf = np.unique(nf[ok], axis=0)
        if len(nf) <= max_faces:
            break
        cell *= 1.25
    c = Clusters(cluster, nf, np.zeros((int(cluster.max()) + 1, 3)))
    return Clusters(cluster, nf, c.mean(v))


def decimate_for_display(
    vertices: np.ndarray,
    faces: np.ndarray,
    max_faces: int = DEFAULT_MAX_FACES,
    values: Sequence[np.ndarray | None] = (),
) -> tuple[np.ndarray, np.ndarray, list[np.ndarray | None]]:
    """:func:`display_clusters` as arrays: positions, faces and per-vertex ``values`` (e.g.
    thickness) averaged per cluster. Meshes already small are returned as is."""
    c = display_clusters(vertices, faces, max_faces)
    vals = [None if x is None else c.mean(np.asarray(x, dtype=float)) for x in values]
    return c.vertices, c.faces, vals


def write_html(
    path: str | Path,
    program: Program,
    vertices: np.ndarray | None = None,
    faces: np.ndarray | None = None,
    thickness: np.ndarray | None = None,
    title: str | None = None,
    max_faces: int = DEFAULT_MAX_FACES,
    robot: dict[str, Any] | None = None,
) -> Path:
    """The interactive page of one program (optionally on its part, coloured by film thickness
    per mesh vertex): :func:`paintnet.viz.view3d.write_view` with one layer, ``program``;
    ``robot``: the arm block of its reach check (:func:`paintnet.robot.view.arm_block`)."""
    from paintnet.viz.view3d import Layer, write_view

    title = title or f"paintnet: {program.num_strokes} strokes, {program.num_poses} poses"
    layer = Layer("program", program, film_um=thickness)
    arm = None if robot is None else dict(robot, layer=layer.name)
    return write_view(
        path, [layer], vertices=vertices, faces=faces, title=title, max_faces=max_faces, robot=arm
    )
