"""Field-of-view and wall occlusion of `in_view` on hand-built geometry."""

from __future__ import annotations

import math

import numpy as np

from ignav.sim.scenes import FURNITURE, WALL
from ignav.sim.visibility import bearing, in_view


def test_bearing_signs():
    assert math.isclose(bearing(0, 0, 0.0, 1, 0), 0.0)
    assert math.isclose(bearing(0, 0, 0.0, 0, 1), math.pi / 2)  # left is positive
    assert math.isclose(bearing(0, 0, math.pi / 2, 1, 0), -math.pi / 2)


def test_field_of_view_range_and_walls(scene):
    # Find a free 3 m x-run in the scene and test along it, with a wall or furniture put in the way.
    kind = scene.kind
    ny, nx = kind.shape
    row, col = next(
        (i, j)
        for i in range(2, ny - 2)
        for j in range(2, nx - 32)
        if (kind[i - 1 : i + 2, j : j + 31] == 0).all()
    )
    c = scene.cell
    x, y = (col + 0.5) * c, (row + 0.5) * c
    gx = x + 3.0 - c
    assert in_view(scene, x, y, 0.0, gx, y)
    assert not in_view(scene, x, y, math.pi, gx, y)  # behind the agent
    assert in_view(scene, x, y, math.radians(44), gx, y)  # just inside ±45°
    assert not in_view(scene, x, y, math.radians(46), gx, y)
    assert not in_view(scene, x, y, 0.0, gx, y, max_range=2.0)
    blocked = scene.kind.copy()
    for value, visible in ((WALL, False), (FURNITURE, True)):
        blocked[row, col + 15] = value
        s = type(scene).__new__(type(scene))
        s.__dict__.update({k: v for k, v in scene.__dict__.items() if k != "_see_through"})
        object.__setattr__(s, "kind", np.array(blocked))
        assert in_view(s, x, y, 0.0, gx, y) is visible
