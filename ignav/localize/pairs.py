"""Held-out (goal image, view) pairs with the truth a localiser is scored against.

Around each goal pose a view is drawn 0.3-5 m away (a standable place), turned towards the goal
with probability `towards` (the goal's bearing plus up to ±45 degrees) or facing anywhere, and
kept so that half of the pairs have the goal inside the view's frustum and unoccluded. Every pair
carries the goal's bearing and range in the view's frame, the frustum label, the shared-content
label (`goal_overlap`: share of the goal image's horizon surfaces this view sees), the goal view's
distance to what it faces, and whether the goal image is blank. numpy + sim only; a pure function
of its arguments.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from omegaconf import OmegaConf
from tqdm import tqdm

from ignav.data.expert import episode_seed
from ignav.errors import IgnavError
from ignav.sim.env import load_scene
from ignav.sim.episodes import sample_episodes
from ignav.sim.render import Renderer
from ignav.sim.scenes import SceneConfig, scene_config
from ignav.sim.views import blank_view
from ignav.sim.visibility import bearing, goal_overlap, in_view
from ignav.task import DIFFICULTIES, PATH_TYPES, SPLITS

TRUTH = ("bearing", "range", "in_frustum", "overlap", "facing_wall_m", "blank_goal")


@dataclass(frozen=True)
class PairSpec:
    """How views are drawn around each goal."""

    views_per_goal: int = 3
    min_distance: float = 0.3
    max_distance: float = 5.0
    towards: float = 0.7
    in_view_share: float = 0.5
    image_size: int = 128
    hfov_deg: float = 90.0
    camera_height: float = 1.25

    def __post_init__(self) -> None:
        if not (isinstance(self.views_per_goal, int) and self.views_per_goal >= 1):
            raise IgnavError(f"views_per_goal must be an integer >= 1, got {self.views_per_goal!r}")
        if not 0.0 <= self.min_distance < self.max_distance:
            raise IgnavError(
                f"need 0 <= min_distance < max_distance, got {self.min_distance}, {self.max_distance}"
            )
        for key in ("towards", "in_view_share"):
            if not 0.0 <= getattr(self, key) <= 1.0:
                raise IgnavError(f"{key} must lie in [0, 1], got {getattr(self, key)!r}")


@dataclass
class Pairs:
    """N pairs: images, poses (x, y, heading), scene seeds and the truth (`TRUTH`, each [N])."""

    goal_rgb: np.ndarray  # uint8 [N, H, W, 3]
    rgb: np.ndarray  # uint8 [N, H, W, 3]
    goal_pose: np.ndarray  # float64 [N, 3]
    pose: np.ndarray  # float64 [N, 3]
    scene_seed: np.ndarray  # int64 [N]
    truth: dict[str, np.ndarray]

    def __len__(self) -> int:
        return len(self.rgb)


def scene_pairs(
    scene_seed: int,
    goals: list[tuple[float, float, float]],
    spec: PairSpec,
    seed: int,
    scene_cfg: SceneConfig | None = None,
) -> Pairs:
    """`spec.views_per_goal` pairs around each goal pose (x, y, heading) of one scene (built with
    `scene_cfg`, the sim's scene overrides; None: GridHouse's defaults)."""
    scene, nav = load_scene(f"gridhouse/{int(scene_seed)}", scene_cfg)
    renderer = Renderer(scene, spec.image_size, spec.image_size, spec.hfov_deg, spec.camera_height)
    cells = nav.standable_points()
    rng = np.random.default_rng([int(seed), int(scene_seed), 0x6C6F63])  # "loc"
    rows: dict[str, list] = {k: [] for k in ("goal_rgb", "rgb", "goal_pose", "pose", *TRUTH)}
    for gx, gy, gh in goals:
        goal_rgb, goal_depth = renderer.render_rgbd(gx, gy, gh)
        facing = float(goal_depth[spec.image_size // 2 - 1, spec.image_size // 2])
        blank = bool(blank_view(goal_rgb))
        d = np.hypot(cells[:, 0] - gx, cells[:, 1] - gy)
        ring = cells[(d >= spec.min_distance) & (d <= spec.max_distance)]
        if not len(ring):
            continue
        for _ in range(spec.views_per_goal):
            want = rng.random() < spec.in_view_share
            for _try in range(200):
                x, y = ring[rng.integers(len(ring))]
                if rng.random() < spec.towards:
                    h = math.atan2(gy - y, gx - x) + rng.uniform(-1.0, 1.0) * math.radians(45)
                else:
                    h = rng.uniform(-math.pi, math.pi)
                h = math.atan2(math.sin(h), math.cos(h))
                seen = in_view(scene, x, y, h, gx, gy, spec.hfov_deg)
                if seen == want:
                    break
            rows["goal_rgb"].append(goal_rgb)
            rows["rgb"].append(renderer.render(x, y, h))
            rows["goal_pose"].append((gx, gy, gh))
            rows["pose"].append((x, y, h))
            rows["bearing"].append(bearing(x, y, h, gx, gy))
            rows["range"].append(math.hypot(gx - x, gy - y))
            rows["in_frustum"].append(seen)
            rows["overlap"].append(
                goal_overlap(scene, x, y, h, gx, gy, gh, spec.hfov_deg, spec.camera_height)
            )
            rows["facing_wall_m"].append(facing)
            rows["blank_goal"].append(blank)
    n = len(rows["rgb"])
    shape = (0, spec.image_size, spec.image_size, 3)
    return Pairs(
        goal_rgb=np.stack(rows["goal_rgb"]) if n else np.zeros(shape, np.uint8),
        rgb=np.stack(rows["rgb"]) if n else np.zeros(shape, np.uint8),
        goal_pose=np.asarray(rows["goal_pose"], np.float64).reshape(n, 3),
        pose=np.asarray(rows["pose"], np.float64).reshape(n, 3),
        scene_seed=np.full(n, int(scene_seed), np.int64),
        truth={
            k: np.asarray(rows[k], np.float64 if k not in ("in_frustum", "blank_goal") else bool)
            for k in TRUTH
        },
    )


def concat(parts: list[Pairs]) -> Pairs:
    """One `Pairs` of several, in order."""
    if not parts:
        raise IgnavError("no pairs to join")
    return Pairs(
        goal_rgb=np.concatenate([p.goal_rgb for p in parts]),
        rgb=np.concatenate([p.rgb for p in parts]),
        goal_pose=np.concatenate([p.goal_pose for p in parts]),
        pose=np.concatenate([p.pose for p in parts]),
        scene_seed=np.concatenate([p.scene_seed for p in parts]),
        truth={k: np.concatenate([p.truth[k] for p in parts]) for k in TRUTH},
    )


def split_goals(data_cfg, split: str, scene_cfg) -> dict[int, list[tuple[float, float, float]]]:
    """{scene seed: goal poses (x, y, heading)} of a split's episodes, as collect samples them in
    scenes built with `scene_cfg`."""
    scenes = data_cfg.scenes[split]
    quota = int(data_cfg.episodes_per_category[split])
    quotas = {(p, d): quota for p in PATH_TYPES for d in DIFFICULTIES}
    out = {}
    for seed in range(int(scenes.seed_start), int(scenes.seed_start) + int(scenes.count)):
        scene, nav = load_scene(f"gridhouse/{seed}", scene_cfg)
        episodes = sample_episodes(scene, nav, quotas, seed=episode_seed(int(data_cfg.seed), seed))
        out[seed] = [(*e.goal_position, e.goal_heading) for e in episodes]
    return out


def build_pairs(cfg, split: str, views_per_goal: int) -> Pairs:
    """The held-out pairs of one split (progress per scene)."""
    spec = PairSpec(
        views_per_goal=int(views_per_goal),
        image_size=int(cfg.sim.width),
        hfov_deg=float(cfg.sim.hfov_deg),
        camera_height=float(cfg.sim.camera_height),
    )
    scene_cfg = scene_config(OmegaConf.to_container(cfg.sim, resolve=True))
    goals = split_goals(cfg.data, split, scene_cfg)
    parts = []
    for seed, poses in tqdm(goals.items(), desc=f"{split} pairs", disable=not cfg.progress):
        parts.append(scene_pairs(seed, poses, spec, int(cfg.seed), scene_cfg))
    return concat(parts)


def check_pairs_config(cfg) -> None:
    """The pairs settings of conf/localize.yaml (split, choose_on, views per goal; square images)."""
    for key in ("split", "choose_on"):
        if cfg[key] not in SPLITS:
            raise IgnavError(f"{key} must be one of {', '.join(SPLITS)}, got {cfg[key]!r}")
    for key in ("views_per_goal", "choose_views_per_goal"):
        v = cfg[key]
        if not (isinstance(v, int) and not isinstance(v, bool) and v >= 1):
            raise IgnavError(f"{key} must be an integer >= 1, got {v!r}")
    if cfg.sim.width != cfg.sim.height:
        raise IgnavError("the pairs need square images: set sim.width == sim.height")
