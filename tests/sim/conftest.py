"""Shared sim fixtures: one generated scene and its NavGrid per test session (building them is the slow part)."""

from __future__ import annotations

import pytest

from ignav.sim.nav import NavGrid
from ignav.sim.scenes import make_scene


@pytest.fixture(scope="session")
def scene():
    """A generated apartment (seed 1)."""
    return make_scene(1)


@pytest.fixture(scope="session")
def nav(scene):
    """The NavGrid of `scene`."""
    return NavGrid(scene)
