"""Whether a point is in the agent's view: inside the horizontal field of view and not behind a wall.

The camera (1.25 m) sees over furniture (at most 0.9 m), so only wall cells occlude. Used to split
results by "goal in view", as a pretraining target, and by the exploring expert.

`view_overlap` asks the question a camera can answer instead: how much of what the goal image
shows (its horizon surfaces, `goal_view_points`) is in this view. The goal position can be in view
while none of the goal image's content is (looking at the goal spot from the side it faces).
"""

from __future__ import annotations

import math

import numpy as np

from ignav.sim.nav import _line_free
from ignav.sim.render import Renderer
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


OVERLAP_COLUMNS = 16  # horizon columns of the goal view whose surfaces `goal_view_points` returns
OVERLAP_SEEN = 0.25  # the goal view's content counts as seen once this share of them is in view


def surface_points(
    depth_row: np.ndarray,
    x: float,
    y: float,
    heading: float,
    hfov_deg: float,
    columns: int = OVERLAP_COLUMNS,
    inset: float = 0.08,
) -> np.ndarray:
    """float [columns, 2]: world points just in front of the surfaces a camera sees at its horizon.

    `depth_row` [W] is one row of perpendicular depth (`Renderer.render_depth(...)[H // 2]`);
    `columns` image columns spread evenly across it are back-projected and pulled `inset` metres
    back towards the camera, so that a sight line to a point stops short of its wall cell.
    """
    w = len(depth_row)
    f = (w / 2) / math.tan(math.radians(hfov_deg) / 2)
    cols = np.linspace(0, w - 1, columns).astype(int)
    off = np.arctan2(w / 2 - 0.5 - cols, f)  # positive: left of the heading
    r = np.asarray(depth_row, np.float64)[cols] / np.cos(off) - inset
    a = heading + off
    return np.stack([x + r * np.cos(a), y + r * np.sin(a)], axis=1)


def goal_view_points(
    scene: Scene,
    gx: float,
    gy: float,
    gh: float,
    hfov_deg: float = 90.0,
    camera_height: float = 1.25,
) -> np.ndarray:
    """`surface_points` of the goal view at (gx, gy, heading gh), from a 64-pixel depth render
    (whatever the image size, so stores and rollouts agree), cached per scene and goal."""
    cache = scene.__dict__.setdefault("_goal_view_points", {})
    key = (float(gx), float(gy), float(gh), float(hfov_deg), float(camera_height))
    if key not in cache:
        depth = Renderer(scene, 64, 64, hfov_deg, camera_height).render_depth(gx, gy, gh)
        cache[key] = surface_points(depth[32], gx, gy, gh, hfov_deg)
    return cache[key]


def view_overlap(
    scene: Scene, x: float, y: float, heading: float, points: np.ndarray, hfov_deg: float = 90.0
) -> float:
    """Share of `points` (a goal view's `surface_points`) in view from (x, y, heading), in [0, 1]:
    how much of what the goal image shows this camera sees (at any range, walls occluding)."""
    if len(points) == 0:
        return 0.0
    seen = sum(in_view(scene, x, y, heading, float(px), float(py), hfov_deg) for px, py in points)
    return seen / len(points)


def goal_overlap(
    scene: Scene,
    x: float,
    y: float,
    heading: float,
    gx: float,
    gy: float,
    gh: float,
    hfov_deg: float = 90.0,
    camera_height: float = 1.25,
) -> float:
    """`view_overlap` of the view at (x, y, heading) with the goal view at (gx, gy, heading gh)."""
    points = goal_view_points(scene, gx, gy, gh, hfov_deg, camera_height)
    return view_overlap(scene, x, y, heading, points, hfov_deg)


def overlap_seen(overlap):
    """bool (or bool array): the overlap reaches `OVERLAP_SEEN`, the goal image's content counts
    as seen (the `goal_overlap` input, the explorer's `overlap` trigger)."""
    return np.asarray(overlap) >= OVERLAP_SEEN - 1e-9
