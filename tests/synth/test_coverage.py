"""The expert programs paint the paintable surface, as the open simulator sees it.

Paintable and covered are defined in :mod:`paintnet.synth.coverage` (outward-normal segment of
standoff length free of the part; film >= the simulator's default ``target_film_um``).
"""

from __future__ import annotations

import numpy as np
import pytest

from paintnet.conventions import CATEGORIES
from paintnet.synth import generate_sample
from paintnet.synth.coverage import expert_coverage
from paintnet.synth.generate import build_part

pytest.importorskip("embreex")

PARTS_PER_CATEGORY = 2
MIN_COVERAGE_PERCENT = {"shelves": 94.0}
"""Default 98 %. Shelves less: their experts keep the gun and the arm (forearm in line) clear of
the part (:mod:`paintnet.robot.tool`), so the back of a narrow, deep cell is reached only
from further forward at up to 70° (shelf 21/0007, 281 mm cells 510 mm deep: 95.1 %, it was
99.2 % with poses no arm could be at)."""


def smallest(category: str, seed: int, candidates: int = 10) -> list[int]:
    """The smallest parts among the first candidates (keeps the simulation short)."""
    areas = [build_part(category, seed, i)[0].mesh.area for i in range(candidates)]
    return [int(i) for i in np.argsort(areas)[:PARTS_PER_CATEGORY]]


@pytest.mark.parametrize("category", CATEGORIES)
def test_expert_covers_98_percent_of_the_paintable_surface(category):
    """98 % (shelves: 94 %, :data:`MIN_COVERAGE_PERCENT`) of the paintable surface at target."""
    for i in smallest(category, 21):
        mesh, program, name = generate_sample(category, 21, i)
        cov = expert_coverage(mesh, program)
        assert cov["paintable_area_percent"] > 90.0, name
        assert cov["coverage_percent"] >= MIN_COVERAGE_PERCENT.get(category, 98.0), (name, cov)
