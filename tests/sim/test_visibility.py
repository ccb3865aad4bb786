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


def test_view_overlap_is_what_the_camera_sees_of_the_goal_view(scene):
    from ignav.sim.nav import NavGrid
    from ignav.sim.visibility import OVERLAP_COLUMNS, goal_view_points, view_overlap

    nav = NavGrid(scene)
    rng = np.random.default_rng(0)
    x0, y0, x1, y1 = scene.bounds
    gx, gy = next((x, y) for x, y in rng.uniform((x0, y0), (x1, y1), (500, 2)) if nav.is_free(x, y))
    for gh in (0.0, math.pi / 2):
        pts = goal_view_points(scene, gx, gy, gh)
        assert pts.shape == (OVERLAP_COLUMNS, 2)
        assert goal_view_points(scene, gx, gy, gh) is pts  # cached per scene and goal
        # Every point lies in front of the goal camera, within ±45° of its heading, at the first
        # wall along its column: the goal camera itself sees all of them.
        assert view_overlap(scene, gx, gy, gh, pts) == 1.0
        assert all(abs(bearing(gx, gy, gh, px, py)) <= math.pi / 4 + 1e-6 for px, py in pts)
        # Facing away from the goal view, none of it is in view.
        assert view_overlap(scene, gx, gy, gh + math.pi, pts) == 0.0
        # A quarter turn leaves the half of the columns on that side (the edge column at ±45°).
        half = view_overlap(scene, gx, gy, gh + math.pi / 4, pts)
        assert 0.4 <= half <= 0.6
    # Hand-made points: two in view ahead, one behind the agent, one behind a wall cell.
    x, y = gx, gy
    ahead = [(x + 0.3, y), (x + 0.3, y + 0.1)]
    assert view_overlap(scene, x, y, 0.0, np.array(ahead)) == 1.0
    assert view_overlap(scene, x, y, 0.0, np.array([*ahead, (x - 0.5, y)])) == 2 / 3
    assert view_overlap(scene, x, y, 0.0, np.zeros((0, 2))) == 0.0
