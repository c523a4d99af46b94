"""The output of a category generator: a part, its taught strokes, a name and its parameters."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from paintnet.synth.paths import Waypoints


@dataclass
class SynthPart:
    """One generated part before timing: mesh (mm), taught strokes, name, design parameters."""

    mesh: Any  # trimesh.Trimesh
    strokes: list[Waypoints]
    name: str
    params: dict[str, Any] = field(default_factory=dict)

    def centred(self) -> SynthPart:
        """The same part moved so that its bounding box is centred on the origin."""
        import trimesh

        offset = -0.5 * (self.mesh.vertices.min(axis=0) + self.mesh.vertices.max(axis=0))
        mesh = trimesh.Trimesh(self.mesh.vertices + offset, self.mesh.faces, process=False)
        strokes = [Waypoints([p + offset for p in w.points], list(w.dirs)) for w in self.strokes]
        return SynthPart(mesh, strokes, self.name, self.params)


def uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


def spacing(rng: np.random.Generator, nominal_mm: float) -> float:
    """An expert's pass spacing: the nominal one, jittered a little (never much wider)."""
    return float(nominal_mm * rng.uniform(0.9, 1.03))
