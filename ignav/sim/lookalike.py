"""Look-alikes of a goal image: views far from the goal that show what the goal image shows.

A camera-only agent STOPs where its view matches the goal image. Where another place of the scene
looks as much like the goal image as the place itself, no camera-only stop can tell them apart from
one view: it fails there or never accepts the real place. This module measures that, per episode,
from the pictures alone (no learned model):

- every scene is sampled on a grid of standable positions (`spacing` m apart, the largest free
  component) at the agent's 12 headings, and every view is rendered with the episode camera and
  averaged down to a `side` x `side` colour descriptor (which blurs brick and checker textures,
  so two stretches of the same wall compare as alike);
- the *reference* views of an episode are the grid views within the STOP region's radius of the
  goal facing the goal's heading: the views a stop must accept. `strict` is the smallest
  descriptor distance (mean absolute difference, 0-255) between one of them and the goal image
  (for a goal on the grid, the goal view itself up to rounding), `typical` their median;
- a *look-alike place* is a grid position at least `far` metres (geodesic) from the goal where
  some heading's view is at most `typical` from the goal image;
- the episode is *ambiguous* when some place `far` m or more away matches `strict`: it looks
  at least as much like the goal image as the best view near the goal;
- `match_precision` is the share of places matching `typical` that lie inside the success
  radius: the chance that a stop at a random such place succeeds.

The figures are about the pixels of one view, not about what a model or a memory of the path can
tell; they say how often the goal image alone does not single out the goal's place. Plain numpy
and the simulator: no torch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ignav.errors import IgnavError
from ignav.sim.agent import HEADINGS, NUM_HEADINGS
from ignav.sim.episodes import Episode
from ignav.sim.experts import StopRegion, heading_difference_deg
from ignav.sim.nav import NavGrid
from ignav.sim.render import Renderer
from ignav.sim.scenes import Scene


@dataclass(frozen=True)
class LookalikeConfig:
    """The grid, the descriptor and the camera of a look-alike measurement."""

    spacing: float = 0.25  # grid step of the candidate positions (m); the agent's forward step
    side: int = 16  # descriptor side: the view averaged down to side x side colours
    far: float = 2.0  # a look-alike stands at least this far (geodesic m) from the goal
    region: StopRegion = field(default_factory=StopRegion)  # where the reference views stand
    image_size: int = 128
    hfov_deg: float = 90.0
    camera_height: float = 1.25

    def __post_init__(self):
        if not 0.05 <= self.spacing <= 2.0:
            raise IgnavError(f"look-alikes: spacing={self.spacing} m; give 0.05 to 2.0")
        if self.side < 1 or self.image_size % self.side:
            raise IgnavError(
                f"look-alikes: side={self.side} must divide image_size={self.image_size} "
                "(e.g. 8, 16 or 32 for 128-px views)"
            )
        if not self.far > 0:
            raise IgnavError(f"look-alikes: far={self.far} m; give a distance > 0")

    def renderer(self, scene: Scene) -> Renderer:
        """The camera these views are rendered with, in `scene`."""
        return Renderer(
            scene, self.image_size, self.image_size, self.hfov_deg, camera_height=self.camera_height
        )


def descriptor(rgb: np.ndarray, side: int) -> np.ndarray:
    """float32 [side * side * 3]: the RGB view [H, W, 3] averaged over side x side blocks."""
    h, w, c = rgb.shape
    if h % side or w % side:
        raise IgnavError(f"look-alikes: a {h}x{w} view does not split into {side}x{side} blocks")
    blocks = rgb.reshape(side, h // side, side, w // side, c).astype(np.float32)
    return blocks.mean(axis=(1, 3)).reshape(-1)


def facing_distance(depth: np.ndarray) -> float:
    """Median depth (m) of the middle half of a depth view's centre row: what the camera faces."""
    h, w = depth.shape
    return float(np.median(depth[h // 2, w // 4 : w - w // 4]))


@dataclass(frozen=True)
class SceneViews:
    """Every grid view of one scene: positions [P, 2] (m) and descriptors [P, 12, D] (uint8)."""

    xy: np.ndarray
    desc: np.ndarray


def grid_positions(nav: NavGrid, spacing: float) -> np.ndarray:
    """[P, 2] grid points `spacing` apart (offset by half a step) on the largest free component."""
    xmax, ymax = nav.scene.bounds[2], nav.scene.bounds[3]
    xs = np.arange(spacing / 2, xmax, spacing)
    ys = np.arange(spacing / 2, ymax, spacing)
    gx, gy = np.meshgrid(xs, ys)
    xy = np.stack([gx.ravel(), gy.ravel()], 1)
    i = np.minimum((xy[:, 1] / nav.cell).astype(int), nav.free.shape[0] - 1)
    j = np.minimum((xy[:, 0] / nav.cell).astype(int), nav.free.shape[1] - 1)
    keep = nav.free[i, j] & (nav.labels[i, j] == nav.largest_component)
    if not keep.any():
        raise IgnavError("look-alikes: the scene has no free grid position")
    return xy[keep]


def render_scene_views(scene: Scene, nav: NavGrid, cfg: LookalikeConfig) -> SceneViews:
    """Render the grid views of `scene` (positions x 12 headings) as descriptors."""
    xy = grid_positions(nav, cfg.spacing)
    renderer = cfg.renderer(scene)
    desc = np.empty((len(xy), NUM_HEADINGS, cfg.side * cfg.side * 3), np.uint8)
    for p, (x, y) in enumerate(xy):
        for k in range(NUM_HEADINGS):
            rgb = renderer.render(float(x), float(y), HEADINGS[k])
            desc[p, k] = np.rint(descriptor(rgb, cfg.side)).astype(np.uint8)
    return SceneViews(xy, desc)


def descriptor_distances(views: SceneViews, goal: np.ndarray) -> np.ndarray:
    """float32 [P, 12]: each grid view's descriptor distance (mean |difference|) to `goal`."""
    return np.abs(views.desc.astype(np.float32) - goal).mean(axis=2)


@dataclass(frozen=True)
class GoalLookalikes:
    """One episode's look-alike figures (distances are descriptor distances, 0-255).

    "Places" are grid positions; a place matches a level when the best of its 12 views is at most
    that distance from the goal image. `strict` is the best reference view's distance (the grid
    view nearest the goal pose that faces its way), `typical` the reference views' median.
    """

    episode_id: str
    n_reference: int  # grid views within the region radius facing the goal heading
    strict: float  # their smallest distance to the goal image (nan without any)
    typical: float  # their median distance (nan without any)
    far_best: float  # the closest view at least `far` m away (inf without any)
    far_best_geodesic: float  # where it stands (geodesic m from the goal)
    far_best_dheading: float  # its heading against the goal's (degrees)
    far_best_same_room: bool  # whether it stands in the goal's room
    far_strict: int  # places >= far m away matching `strict`
    far_typical: int  # places >= far m away matching `typical`
    far_typical_same_room: int  # of those, in the goal's room
    near_typical: int  # places within the success radius matching `typical`
    best_index: tuple[int, int]  # (position, heading) of the closest far view in the SceneViews
    strict_index: tuple[int, int]  # (position, heading) of the best reference view

    @property
    def ambiguous(self) -> bool:
        """Some place `far` m or more away looks at least as alike as the best reference view."""
        return self.far_strict > 0

    @property
    def match_precision(self) -> float:
        """Share of places matching `typical` that lie within the success radius (nan if none)."""
        n = self.near_typical + self.far_typical
        return self.near_typical / n if n else float("nan")


def goal_lookalikes(
    episode: Episode,
    scene: Scene,
    nav: NavGrid,
    views: SceneViews,
    cfg: LookalikeConfig,
    success_radius: float = 1.0,
    goal_rgb: np.ndarray | None = None,
) -> GoalLookalikes:
    """The look-alike figures of one episode, against its scene's grid views. `goal_rgb`: the
    goal image, where the caller has rendered it with `cfg.renderer` (rendered here otherwise)."""
    gx, gy = episode.goal_position
    if goal_rgb is None:
        goal_rgb = cfg.renderer(scene).render(gx, gy, episode.goal_heading)
    dist = descriptor_distances(views, descriptor(goal_rgb, cfg.side))  # [P, 12]
    geo = nav.distance_field((gx, gy)).distances(views.xy)  # [P], inf where unreachable
    dh = np.array([heading_difference_deg(h, episode.goal_heading) for h in HEADINGS])
    reachable = np.isfinite(geo)
    ref_pos = np.flatnonzero(reachable & (geo < cfg.region.radius))
    ref_k = int(np.argmin(dh))  # the goal's own heading (episode headings are multiples of 30)
    ref = dist[ref_pos, ref_k]
    strict = float(ref.min()) if ref.size else math.nan
    strict_index = (int(ref_pos[np.argmin(ref)]), ref_k) if ref.size else (-1, -1)
    typical = float(np.median(ref)) if ref.size else math.nan
    far = reachable & (geo >= cfg.far)
    near = reachable & (geo < success_radius)
    room = scene.rooms_at(views.xy[:, 0], views.xy[:, 1]) == scene.room_at(gx, gy)
    best = dist.min(axis=1)  # [P]: each place's best view (nan references match nothing)
    p, k, far_best = -1, -1, math.inf
    if far.any():
        masked = np.where(far[:, None], dist, np.inf)
        p, k = (int(v) for v in np.unravel_index(int(np.argmin(masked)), masked.shape))
        far_best = float(masked[p, k])
    return GoalLookalikes(
        episode_id=episode.episode_id,
        n_reference=int(ref.size),
        strict=strict,
        typical=typical,
        far_best=far_best,
        far_best_geodesic=float(geo[p]) if p >= 0 else math.nan,
        far_best_dheading=float(dh[k]) if k >= 0 else math.nan,
        far_best_same_room=bool(room[p]) if p >= 0 else False,
        far_strict=int((far & (best <= strict)).sum()),
        far_typical=int((far & (best <= typical)).sum()),
        far_typical_same_room=int((far & room & (best <= typical)).sum()),
        near_typical=int((near & (best <= typical)).sum()),
        best_index=(p, k),
        strict_index=strict_index,
    )
