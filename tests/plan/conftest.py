"""Shared fixtures of the plan tests: one convex box part and its prepared surface."""

from __future__ import annotations

import pytest
import trimesh

from paintnet.sim import SprayParams, prepare_surface


@pytest.fixture(scope="module")
def box():
    return trimesh.creation.box((500.0, 360.0, 240.0))


@pytest.fixture(scope="module")
def surface(box):
    return prepare_surface(box, SprayParams())
