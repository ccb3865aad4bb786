"""(goal image, view) pairs with dense per-column targets, free from the renderer.

For every image column the renderer knows the wall's perpendicular depth (the row just above the
horizon always shows wall: furniture stays below the camera) and so the world point that column
hits. Two columns of a goal image and a view *correspond* when their hit points lie within
`match_m` of each other, seen from the same side of the wall (the points pulled 2 cm back towards
each camera stay within `match_m` + 4 cm too; a wall's two faces are a cell apart).

Pairs are drawn as `ignav.localize.pairs.scene_pairs` draws its held-out ones: a goal pose at a
standable place (a share of them facing a wall nearer than `near_wall_m`, the geometric
localiser's hardest case), a view 0.3-5 m away, turned towards the goal with probability `towards`
(its bearing plus up to 45 degrees) or facing anywhere. `column_batch(spec, seed, step, ...)` is a
pure function of its arguments. numpy + sim only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ignav.errors import IgnavError
from ignav.sim.env import load_scene
from ignav.sim.render import Renderer
from ignav.sim.visibility import surface_points

SIDE_INSET = 0.02  # metres: the hit points pulled back towards each camera for the side test


@dataclass(frozen=True)
class ColumnPairSpec:
    """How pairs are drawn and labelled."""

    image_size: int = 128
    hfov_deg: float = 90.0
    camera_height: float = 1.25
    min_distance: float = 0.3
    max_distance: float = 5.0
    towards: float = 0.8
    near_wall: float = 0.25  # share of goals facing a wall nearer than near_wall_m
    near_wall_m: float = 0.75
    match_m: float = 0.05

    def __post_init__(self) -> None:
        if not 0.0 <= self.min_distance < self.max_distance:
            raise IgnavError(
                f"need 0 <= min_distance < max_distance, got {self.min_distance}, {self.max_distance}"
            )
        for key in ("towards", "near_wall"):
            if not 0.0 <= getattr(self, key) <= 1.0:
                raise IgnavError(f"{key} must lie in [0, 1], got {getattr(self, key)!r}")


@dataclass
class ColumnPairs:
    """N pairs with per-column targets (W columns)."""

    goal_rgb: np.ndarray  # uint8 [N, H, W, 3]
    rgb: np.ndarray  # uint8 [N, H, W, 3]
    goal_depth: np.ndarray  # float32 [N, W] perpendicular depth of each goal column (m)
    depth: np.ndarray  # float32 [N, W]
    match: np.ndarray  # int64 [N, W]: the view column each goal column corresponds to, -1: none
    goal_pose: np.ndarray  # float64 [N, 3]
    pose: np.ndarray  # float64 [N, 3]
    scene_seed: np.ndarray  # int64 [N]

    def __len__(self) -> int:
        return len(self.rgb)


def horizon_depth(depth: np.ndarray) -> np.ndarray:
    """float32 [W]: the row of a perpendicular-depth image just above the horizon (always wall)."""
    return np.asarray(depth[depth.shape[0] // 2 - 1], np.float32)


def column_matches(
    goal_row: np.ndarray,
    goal_pose,
    row: np.ndarray,
    pose,
    hfov_deg: float,
    match_m: float = 0.05,
) -> np.ndarray:
    """int64 [W]: for each goal column, the view column whose hit point is nearest to its own when
    within `match_m` and on the same side of the wall, else -1."""
    w = len(goal_row)
    pg = surface_points(goal_row, *goal_pose, hfov_deg, columns=w, inset=0.0)
    pv = surface_points(row, *pose, hfov_deg, columns=w, inset=0.0)
    sg = surface_points(goal_row, *goal_pose, hfov_deg, columns=w, inset=SIDE_INSET)
    sv = surface_points(row, *pose, hfov_deg, columns=w, inset=SIDE_INSET)
    d = np.hypot(pg[:, None, 0] - pv[None, :, 0], pg[:, None, 1] - pv[None, :, 1])
    side = np.hypot(sg[:, None, 0] - sv[None, :, 0], sg[:, None, 1] - sv[None, :, 1])
    d = np.where(side <= match_m + 2 * SIDE_INSET, d, np.inf)
    j = np.argmin(d, axis=1)
    return np.where(d[np.arange(w), j] <= match_m, j, -1).astype(np.int64)


def _goal_pose(renderer, cells, rng, spec: ColumnPairSpec):
    near = rng.random() < spec.near_wall
    for _try in range(40 if near else 1):
        gx, gy = cells[rng.integers(len(cells))]
        gh = float(rng.uniform(-math.pi, math.pi))
        rgb, depth = renderer.render_rgbd(gx, gy, gh)
        row = horizon_depth(depth)
        if not near or row[len(row) // 2] < spec.near_wall_m:
            break
    return (float(gx), float(gy), gh), rgb, row


def scene_column_pairs(scene_seed: int, n: int, spec: ColumnPairSpec, rng) -> ColumnPairs:
    """`n` pairs in scene `gridhouse/<scene_seed>`, one goal each, drawn with `rng`."""
    scene, nav = load_scene(f"gridhouse/{int(scene_seed)}")
    s = spec.image_size
    renderer = Renderer(scene, s, s, spec.hfov_deg, spec.camera_height)
    cells = nav.standable_points()
    out = {k: [] for k in ("goal_rgb", "rgb", "goal_depth", "depth", "match", "goal_pose", "pose")}
    while len(out["rgb"]) < n:
        goal_pose, goal_rgb, goal_row = _goal_pose(renderer, cells, rng, spec)
        gx, gy, _ = goal_pose
        d = np.hypot(cells[:, 0] - gx, cells[:, 1] - gy)
        ring = cells[(d >= spec.min_distance) & (d <= spec.max_distance)]
        if not len(ring):
            continue
        x, y = ring[rng.integers(len(ring))]
        if rng.random() < spec.towards:
            h = math.atan2(gy - y, gx - x) + rng.uniform(-1.0, 1.0) * math.radians(45)
        else:
            h = rng.uniform(-math.pi, math.pi)
        pose = (float(x), float(y), math.atan2(math.sin(h), math.cos(h)))
        rgb, depth = renderer.render_rgbd(*pose)
        row = horizon_depth(depth)
        out["goal_rgb"].append(goal_rgb)
        out["rgb"].append(rgb)
        out["goal_depth"].append(goal_row)
        out["depth"].append(row)
        out["match"].append(
            column_matches(goal_row, goal_pose, row, pose, spec.hfov_deg, spec.match_m)
        )
        out["goal_pose"].append(goal_pose)
        out["pose"].append(pose)
    return ColumnPairs(
        goal_rgb=np.stack(out["goal_rgb"]),
        rgb=np.stack(out["rgb"]),
        goal_depth=np.stack(out["goal_depth"]),
        depth=np.stack(out["depth"]),
        match=np.stack(out["match"]),
        goal_pose=np.asarray(out["goal_pose"], np.float64),
        pose=np.asarray(out["pose"], np.float64),
        scene_seed=np.full(n, int(scene_seed), np.int64),
    )


def join(parts: list[ColumnPairs]) -> ColumnPairs:
    """One `ColumnPairs` of several, in order."""
    if not parts:
        raise IgnavError("no column pairs to join")
    return ColumnPairs(
        **{
            k: np.concatenate([getattr(p, k) for p in parts])
            for k in ColumnPairs.__dataclass_fields__
        }
    )


def column_batch(
    spec: ColumnPairSpec,
    seed: int,
    step: int,
    scene_range: tuple[int, int],
    scenes: int,
    per_scene: int,
) -> ColumnPairs:
    """The training batch of `step`: `per_scene` pairs in each of `scenes` scenes drawn from the
    seed range [lo, hi); a pure function of its arguments."""
    lo, hi = int(scene_range[0]), int(scene_range[1])
    rng = np.random.default_rng([int(seed), int(step), 0x636F6C])  # "col"
    seeds = rng.integers(lo, hi, size=int(scenes))
    return join([scene_column_pairs(int(s), int(per_scene), spec, rng) for s in seeds])
