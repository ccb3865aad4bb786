"""Whether a point is in the agent's view: inside the horizontal field of view and not behind a wall.

The camera (1.25 m) sees over furniture (at most 0.9 m), so only wall cells occlude. Used to split
results by "goal in view", as a pretraining target, and by the exploring expert.
"""

from __future__ import annotations

import math

import numpy as np

from ignav.sim.nav import _line_free
from ignav.sim.scenes import WALL, Scene


def bearing(x: float, y: float, heading: float, px: float, py: float) -> float:
    """Angle of point p in the agent's frame, in (-pi, pi]: 0 straight ahead, positive to the left."""
    a = math.atan2(py - y, px - x) - heading
    return math.atan2(math.sin(a), math.cos(a))


def in_view(
    scene: Scene,
    x: float,
    y: float,
    heading: float,
    px: float,
    py: float,
    hfov_deg: float = 90.0,
    max_range: float = math.inf,
) -> bool:
    """True if p lies within ±hfov/2 of the heading, within max_range, with no wall cell on the sight line."""
    if math.hypot(px - x, py - y) > max_range:
        return False
    if abs(bearing(x, y, heading, px, py)) > math.radians(hfov_deg) / 2.0 + 1e-9:
        return False
    return bool(_line_free(_see_through(scene), scene.cell, x, y, px, py))


def _see_through(scene: Scene) -> np.ndarray:
    """uint8 [ny, nx]: 1 where the camera's sight line passes (floor and furniture), cached per scene."""
    grid = scene.__dict__.get("_see_through")
    if grid is None:
        grid = (scene.kind != WALL).astype(np.uint8)
        object.__setattr__(scene, "_see_through", grid)
    return grid
