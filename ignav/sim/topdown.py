"""Top-down maps of a scene with the agent's path, the shortest path and start/goal markers.

Pure numpy rasterisation (no plotting library), so it is fast enough to call per episode in
evaluation. The image has +y up (row 0 is the top of the scene), like the expert-trajectory
figures of the paper: rooms tinted by their floor colour, walls dark, furniture in its own colour,
pictures as coloured marks on the wall they hang on, the shortest path in green, the agent's path in
blue, the start as a green disc and the goal as a red disc, each with a heading tick when given.
"""

from __future__ import annotations

import itertools
import math
import os
import weakref

import imageio.v3 as iio
import numpy as np

from ignav.io import atomic_file
from ignav.sim.scenes import FURNITURE, WALL, Scene

WALL_RGB = (45, 45, 50)
AGENT_PATH_RGB = (30, 90, 230)
SHORTEST_PATH_RGB = (20, 170, 60)
START_RGB = (20, 170, 60)
GOAL_RGB = (220, 40, 40)


# Maps without overlays per scene and scale: videos draw one map per step of the same scene.
_BASES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _base(scene: Scene, scale: int) -> np.ndarray:
    """The map without overlays (cached; callers get a copy), +y up."""
    per_scene = _BASES.setdefault(scene, {})
    if scale not in per_scene:
        per_scene[scale] = _draw_base(scene, scale)
    return per_scene[scale].copy()


def _draw_base(scene: Scene, scale: int) -> np.ndarray:
    """The map without overlays, one scene cell = `scale * cell` pixels, +y up."""
    rooms = np.clip(scene.room, 0, None)
    floor = 0.55 * scene.floor_col[rooms, 0] + 0.45  # pale room tints
    img = floor.astype(np.float32)
    furn = scene.kind == FURNITURE
    img[furn] = 0.85 * scene.furn_col[np.clip(scene.furniture[furn], 0, None)]
    img[scene.kind == WALL] = np.asarray(WALL_RGB, np.float32) / 255.0
    # Pictures: colour the wall cell they hang on with the picture's motif colour.
    has = (scene.picture >= 0).any(-1)
    if has.any():
        pid = scene.picture.max(-1)[has]
        img[has] = scene.pic_col[pid, 2]
    img = (np.clip(img, 0, 1) * 255).astype(np.uint8)
    px = max(1, round(scale * scene.cell))
    img = np.repeat(np.repeat(img, px, 0), px, 1)
    return np.ascontiguousarray(img[::-1])


def _to_px(scene: Scene, img: np.ndarray, x: float, y: float) -> tuple[float, float]:
    h, w = img.shape[:2]
    xmax, ymax = scene.bounds[2], scene.bounds[3]
    return (x / xmax * w, (1.0 - y / ymax) * h)  # (col, row)


def _disc(img: np.ndarray, col: float, row: float, radius: float, rgb) -> None:
    h, w = img.shape[:2]
    r0, r1 = max(int(row - radius), 0), min(int(row + radius) + 2, h)
    c0, c1 = max(int(col - radius), 0), min(int(col + radius) + 2, w)
    if r0 >= r1 or c0 >= c1:
        return
    rr, cc = np.mgrid[r0:r1, c0:c1]
    mask = (rr + 0.5 - row) ** 2 + (cc + 0.5 - col) ** 2 <= radius * radius
    img[r0:r1, c0:c1][mask] = rgb


def _polyline(img: np.ndarray, pts: list[tuple[float, float]], width: float, rgb) -> None:
    step = max(width / 2, 0.5)
    for (c0, r0), (c1, r1) in itertools.pairwise(pts):
        n = max(int(math.hypot(c1 - c0, r1 - r0) / step), 1)
        for k in range(n + 1):
            t = k / n
            _disc(img, c0 + t * (c1 - c0), r0 + t * (r1 - r0), width / 2, rgb)


def _marker(img: np.ndarray, scene: Scene, pose, rgb, radius: float) -> None:
    col, row = _to_px(scene, img, pose[0], pose[1])
    _disc(img, col, row, radius + 1.5, (255, 255, 255))
    _disc(img, col, row, radius, rgb)
    if len(pose) > 2 and pose[2] is not None:
        # Heading tick: image rows grow downwards, hence the minus on the y component.
        tip = (col + 2.2 * radius * math.cos(pose[2]), row - 2.2 * radius * math.sin(pose[2]))
        _polyline(img, [(col, row), tip], max(radius / 2, 1.5), rgb)


def draw_topdown(
    scene: Scene,
    path=None,
    shortest_path=None,
    start=None,
    goal=None,
    scale: int = 30,
) -> np.ndarray:
    """Top-down map uint8 [H, W, 3] of `scene` with optional overlays.

    Args:
        scene: the scene to draw.
        path: the agent's positions [(x, y), ...] (blue).
        shortest_path: a polyline [(x, y), ...] such as `DistanceField.shortest_path` (green).
        start: (x, y) or (x, y, heading_rad) start marker (green).
        goal: (x, y) or (x, y, heading_rad) goal marker (red).
        scale: pixels per metre.
    """
    img = _base(scene, scale)
    width = max(scale / 8, 2.0)
    for line, rgb in ((shortest_path, SHORTEST_PATH_RGB), (path, AGENT_PATH_RGB)):
        if line is not None and len(line) > 0:
            pts = [_to_px(scene, img, float(p[0]), float(p[1])) for p in line]
            _polyline(img, pts, width, rgb)
    radius = max(scale / 5, 3.0)
    for pose, rgb in ((start, START_RGB), (goal, GOAL_RGB)):
        if pose is not None:
            _marker(img, scene, [float(v) for v in pose], rgb, radius)
    return img


def save_topdown(path_png: str | os.PathLike, scene: Scene, **overlays) -> None:
    """Draw with `draw_topdown(scene, **overlays)` and write a PNG atomically."""
    img = draw_topdown(scene, **overlays)
    with atomic_file(path_png) as tmp:
        iio.imwrite(tmp, img, extension=".png")
