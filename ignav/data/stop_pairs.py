"""(observation, goal) view pairs around goal poses, labelled with the STOP region, for the stop detector.

The question a stop detector answers is "does my view show the place the goal image was taken?",
and the hard cases are all near the goal: a step too far, a turn away, the same wall from 1.5 m.
So pairs are drawn around each goal pose, unlike the pretraining banks (ignav.data.pairs), which
spread them over near, same-room and other-room cases:

- `goals_per_scene` goal poses: a standable cell of the scene's largest free component and one of
  the agent's 12 headings (ignav.sim.agent.HEADINGS), as episode goals are;
- per goal, `near` views within `near_radius` metres (Euclidean): the radius uniform on
  [0, near_radius), or on [0, 0.5) for a fifth of them; the heading within one turn of the goal's
  for 30% of them, any of the 12 otherwise;
- per goal, `behind` views on the way in along the goal's line of sight: `behind_range` metres
  (uniform) back from the goal along its heading, up to `BEHIND_LATERAL` m to the side, heading
  within one turn of the goal's. Their views hold the goal image's content from further back
  (the same wall, smaller), which is how a walk up to the goal looks: the false alarms a detector
  trained on near views alone makes 2-5 m short of the goal;
- per goal, `room` views anywhere in the goal's room (any of the 12 headings): the other walls
  of a room share its colours, so the same room seen from elsewhere is the other confuser (a
  detector without them STOPs 2-4 m away, facing the opposite way);
- per goal, `far` views anywhere in the scene (any of the 12 headings);
- per goal, `lookalike` views from the goal image's look-alike places (`ignav.sim.lookalike`):
  the scene's grid views (`LOOKALIKE_GRID`: 0.5 m apart, 32-px colour descriptors) at least 2 m
  from the goal whose descriptor is closest to the goal image's, one per place. They are the
  views a detector trained on random room views confuses with the goal: a wall of the same
  colour at the same distance, the same wall further along. Chosen, not drawn: the other views
  are the same with or without them.

Every pair gets the geodesic distance from the view to the goal (the goal's distance field) and the
heading difference; `stop_labels` turns them into the target "inside the STOP region"
(`ignav.sim.experts.in_stop_region`: within `radius` m, facing within `angle_deg` of the goal
heading), the region where the goal image shows what the camera sees. Views are rendered at the
simulator's camera size, so the detector sees what a rollout's camera gives it. A scene's pairs are
a pure function of (scene seed, rng seed). Plain numpy and the simulator: no torch.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ignav.data.pairs import _standable
from ignav.errors import IgnavError
from ignav.sim.agent import HEADINGS, NUM_HEADINGS
from ignav.sim.experts import StopRegion, heading_difference_deg
from ignav.sim.lookalike import (
    LookalikeConfig,
    descriptor,
    descriptor_distances,
    render_scene_views,
)
from ignav.sim.nav import NavGrid
from ignav.sim.render import Renderer
from ignav.sim.scenes import SceneConfig, make_scene

TURN_SHARE = 0.3  # near views whose heading is within one turn of the goal's
CLOSE_SHARE = 0.2  # near views drawn within CLOSE_RADIUS instead of near_radius
CLOSE_RADIUS = 0.5
BEHIND_LATERAL = 0.5  # metres to either side of the goal's line of sight for `behind` views
# The grid `lookalike` views are chosen from: coarse and small, so that rendering it adds about half
# to a scene's other pairs (0.9 -> 1.3 s for sdroom24's recipe; its camera's field of view and
# height are the pairs').
LOOKALIKE_GRID = LookalikeConfig(spacing=0.5, side=8, image_size=32)


@dataclass(frozen=True)
class StopPairConfig:
    """What a scene's pairs are: how many, where, and the camera that renders them."""

    goals_per_scene: int = 8
    near: int = 16
    far: int = 4
    near_radius: float = 2.0
    behind: int = 12
    behind_range: tuple[float, float] = (0.5, 5.0)
    room: int = 8
    lookalike: int = 0
    image_size: int = 128
    hfov_deg: float = 90.0
    camera_height: float = 1.25
    scene: SceneConfig | None = None

    def __post_init__(self):
        counts = (self.goals_per_scene, self.near, self.far, self.behind, self.room, self.lookalike)
        if min(counts) < 0 or self.goals_per_scene < 1 or sum(counts[1:]) < 1:
            raise IgnavError(
                "stop detector pairs: goals_per_scene must be >= 1 and near + behind + room + far "
                f"+ lookalike >= 1, none below 0 (got goals_per_scene={self.goals_per_scene}, "
                f"near={self.near}, behind={self.behind}, room={self.room}, far={self.far}, "
                f"lookalike={self.lookalike})"
            )
        lo, hi = (float(v) for v in self.behind_range)
        if not 0 <= lo < hi:
            raise IgnavError(
                f"stop detector pairs: behind_range={list(self.behind_range)}; give [lo, hi] "
                "metres with 0 <= lo < hi"
            )
        if not self.near_radius > 0:
            raise IgnavError(
                f"stop detector pairs: near_radius={self.near_radius}; give metres > 0"
            )

    @property
    def per_scene(self) -> int:
        """Pairs rendered per scene."""
        return self.goals_per_scene * (
            self.near + self.behind + self.room + self.far + self.lookalike
        )


@dataclass
class StopPairs:
    """Rendered pairs: observation i is paired with goal image goal_index[i]."""

    obs: np.ndarray  # uint8 [N, S, S, 3]
    goals: np.ndarray  # uint8 [G, S, S, 3]
    goal_index: np.ndarray  # int64 [N]
    distance: np.ndarray  # float32 [N] geodesic metres to the goal
    dheading_deg: np.ndarray  # float32 [N] |heading - goal heading| in [0, 180]

    def __len__(self) -> int:
        return len(self.obs)

    @staticmethod
    def concat(parts: list[StopPairs]) -> StopPairs:
        """One StopPairs from several (goal indices shifted to the joined goal list)."""
        offsets = np.cumsum([0] + [len(p.goals) for p in parts[:-1]])
        return StopPairs(
            np.concatenate([p.obs for p in parts]),
            np.concatenate([p.goals for p in parts]),
            np.concatenate([p.goal_index + o for p, o in zip(parts, offsets, strict=True)]),
            np.concatenate([p.distance for p in parts]),
            np.concatenate([p.dheading_deg for p in parts]),
        )


def stop_labels(pairs: StopPairs, region: StopRegion) -> np.ndarray:
    """bool [N]: the pair's view is inside `region` of its goal (the detector's target)."""
    return (pairs.distance < region.radius) & (pairs.dheading_deg <= region.angle_deg + 1e-3)


def render_stop_pairs(scene_seed: int, cfg: StopPairConfig, rng_seed: int) -> StopPairs:
    """The `cfg.per_scene` pairs of one scene (a pure function of the two seeds)."""
    scene = make_scene(int(scene_seed), cfg.scene)
    nav = NavGrid(scene)
    cells = _standable(nav)
    room_of = scene.rooms_at(cells[:, 0], cells[:, 1])
    rng = np.random.default_rng([int(rng_seed), int(scene_seed)])
    renderer = Renderer(
        scene, cfg.image_size, cfg.image_size, cfg.hfov_deg, camera_height=cfg.camera_height
    )
    grid = None
    if cfg.lookalike:
        grid_cfg = dataclasses.replace(
            LOOKALIKE_GRID, hfov_deg=cfg.hfov_deg, camera_height=cfg.camera_height
        )
        grid = (grid_cfg, render_scene_views(scene, nav, grid_cfg))
        small = grid_cfg.renderer(scene)
    obs, goals, goal_index, distance, dheading = [], [], [], [], []
    for g in range(cfg.goals_per_scene):
        gx, gy = cells[rng.integers(len(cells))]
        gk = int(rng.integers(NUM_HEADINGS))
        goals.append(renderer.render(gx, gy, HEADINGS[gk]))
        field = nav.distance_field((gx, gy))
        poses: list[tuple[float, float, int]] = []
        while len(poses) < cfg.near:
            radius = CLOSE_RADIUS if rng.random() < CLOSE_SHARE else cfg.near_radius
            r, a = radius * rng.random(), 2 * math.pi * rng.random()
            x, y = gx + r * math.cos(a), gy + r * math.sin(a)
            if not (nav.is_free(x, y) and math.isfinite(field.distance(x, y))):
                continue
            turn = int(rng.integers(-1, 2)) if rng.random() < TURN_SHARE else int(rng.integers(12))
            poses.append((x, y, (gk + turn) % NUM_HEADINGS))
        lo, hi = cfg.behind_range
        ux, uy = math.cos(HEADINGS[gk]), math.sin(HEADINGS[gk])
        tries = 0
        while len(poses) < cfg.near + cfg.behind:
            back, side = lo + (hi - lo) * rng.random(), BEHIND_LATERAL * (2 * rng.random() - 1)
            x, y = gx - back * ux - side * uy, gy - back * uy + side * ux
            tries += 1
            if tries > 50 * cfg.behind:  # a goal facing out from a wall: no room behind it
                x, y = cells[rng.integers(len(cells))]
            elif not (nav.is_free(x, y) and math.isfinite(field.distance(x, y))):
                continue
            poses.append((x, y, (gk + int(rng.integers(-1, 2))) % NUM_HEADINGS))
        in_room = cells[room_of == scene.room_at(gx, gy)]
        in_room = in_room if len(in_room) else cells
        for _ in range(cfg.room):
            x, y = in_room[rng.integers(len(in_room))]
            poses.append((float(x), float(y), int(rng.integers(NUM_HEADINGS))))
        for _ in range(cfg.far):
            x, y = cells[rng.integers(len(cells))]
            poses.append((float(x), float(y), int(rng.integers(NUM_HEADINGS))))
        if grid is not None:
            poses += _lookalike_poses(
                grid, small.render(gx, gy, HEADINGS[gk]), field, cfg.lookalike
            )
        for x, y, k in poses:
            obs.append(renderer.render(x, y, HEADINGS[k]))
            goal_index.append(g)
            distance.append(field.distance(x, y))
            dheading.append(heading_difference_deg(HEADINGS[k], HEADINGS[gk]))
        nav._fields.clear()  # one field per goal, not reused: keep the grid's cache small
    return StopPairs(
        np.stack(obs),
        np.stack(goals),
        np.array(goal_index, np.int64),
        np.array(distance, np.float32),
        np.array(dheading, np.float32),
    )


def _lookalike_poses(grid, goal_small: np.ndarray, field, n: int) -> list[tuple[float, float, int]]:
    """The n grid views >= the grid's `far` m from the goal most like its image, one per place."""
    grid_cfg, views = grid
    dist = descriptor_distances(views, descriptor(goal_small, grid_cfg.side))  # [P, 12]
    geo = field.distances(views.xy)
    best_k = dist.argmin(axis=1)
    best = np.where(np.isfinite(geo) & (geo >= grid_cfg.far), dist.min(axis=1), np.inf)
    order = np.argsort(best, kind="stable")[:n]
    order = order[np.isfinite(best[order])]
    return [(float(views.xy[p, 0]), float(views.xy[p, 1]), int(best_k[p])) for p in order]
