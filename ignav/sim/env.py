"""`gymnasium.Env` for image-goal navigation in GridHouse ("ignav/GridHouse-v0").

Observation: {"rgb", "goal_rgb"} uint8 [H, W, 3]; the goal image is rendered at the episode's goal
pose. Actions: Discrete(4) (STOP, MOVE_FORWARD, TURN_LEFT, TURN_RIGHT). An episode terminates on STOP
and is truncated at the step limit of its difficulty. Reward, as Habitat's nav task: the decrease of
geodesic distance to the goal, minus 0.01 per step, plus 2.5 for a successful STOP. `info` carries
the measures of ignav.sim.metrics, computed each step (success and SPL are only non-zero once STOP
was called); rollouts report these, so each measure has one definition. `info["collided"]` says
whether the last action bumped into something, `info["collision_kind"]` what ("wall" or "furniture").
`info["position"]` and `info["heading"]` give the agent's pose. The env meets the env protocol
(ignav.sim.protocol, docs/ENV_PROTOCOL.md): privileged sensors by name (`sensor`) and the expert of
a `data.expert` spec bound to the env's state (`expert`).

Scenes, NavGrids and renderers are cached per (scene_id, scene config) in a module-level LRU shared
by every env of a process (32 envs side by side reuse one scene), and each NavGrid caches its
distance fields per goal, so many episodes of one scene are cheap.

With `episodes=None`, `reset()` samples a fresh episode in scene "gridhouse/<n>" with n drawn from
the env's seeded `np_random`; with a list, episodes are served in order, cycling; either can be
overridden per call with `options={"episode": ep}`.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from typing import ClassVar

import gymnasium as gym
import numpy as np

from ignav.errors import IgnavError
from ignav.sim.agent import AgentState, check_action, collision_kind, heading_index, step_agent
from ignav.sim.episodes import Episode, sample_episodes
from ignav.sim.experts import StopRegion, expert_from_spec, in_stop_region
from ignav.sim.metrics import soft_spl, spl, success
from ignav.sim.nav import NavGrid
from ignav.sim.protocol import SENSORS
from ignav.sim.render import Renderer, check_camera
from ignav.sim.scenes import SceneConfig, scene_from_id
from ignav.sim.step_inputs import env_overlap, env_step_inputs
from ignav.sim.visibility import bearing, in_view
from ignav.task import DIFFICULTIES, MOVE_FORWARD, NUM_ACTIONS, PATH_TYPES, STOP

DEFAULT_STEP_LIMITS = {"easy": 100, "medium": 350, "hard": 350}
_SCENE_CACHE: OrderedDict = OrderedDict()
_SCENE_CACHE_SIZE = 8


def load_scene(scene_id: str, scene_cfg: SceneConfig | None = None):
    """(scene, nav) for a scene id, from the process-wide LRU cache."""
    key = (scene_id, scene_cfg)
    hit = _SCENE_CACHE.get(key)
    if hit is None:
        scene = scene_from_id(scene_id, scene_cfg)
        hit = (scene, NavGrid(scene))
        _SCENE_CACHE[key] = hit
        if len(_SCENE_CACHE) > _SCENE_CACHE_SIZE:
            _SCENE_CACHE.popitem(last=False)
    else:
        _SCENE_CACHE.move_to_end(key)
    return hit


class GridHouseEnv(gym.Env):
    """Image-goal navigation in a procedural apartment."""

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"]}

    def __init__(
        self,
        episodes: list[Episode] | None = None,
        width: int = 128,
        height: int = 128,
        hfov_deg: float = 90.0,
        step_limits: dict[str, int] | None = None,
        success_distance: float = 1.0,
        scene_cfg: SceneConfig | None = None,
        camera_height: float = 1.25,
        render_mode: str | None = None,
    ) -> None:
        # Every argument is checked here, before anything is built: one IgnavError naming it.
        check_camera(width, height, hfov_deg, camera_height)
        self.episodes = list(episodes) if episodes is not None else None
        if self.episodes is not None and not self.episodes:
            raise IgnavError("GridHouseEnv got an empty episode list")
        bad = [e for e in self.episodes or () if not isinstance(e, Episode)]
        if bad:
            raise IgnavError(f"episodes must be Episode objects, got a {type(bad[0]).__name__}")
        self.step_limits = dict(DEFAULT_STEP_LIMITS if step_limits is None else step_limits)
        missing = [d for d in DIFFICULTIES if d not in self.step_limits]
        if missing or not all(
            isinstance(v, int | np.integer) and not isinstance(v, bool) and v >= 1
            for v in self.step_limits.values()
        ):
            raise IgnavError(
                f"step_limits needs a positive integer limit for each of {DIFFICULTIES}, got {self.step_limits}"
            )
        if not (
            isinstance(success_distance, int | float)
            and not isinstance(success_distance, bool)
            and 0 < success_distance < math.inf
        ):
            raise IgnavError(
                f"success_distance must be a positive number of metres, got {success_distance!r}"
            )
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise IgnavError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}"
            )
        if scene_cfg is not None and not isinstance(scene_cfg, SceneConfig):
            raise IgnavError(f"scene_cfg must be a SceneConfig, got {type(scene_cfg).__name__}")
        self.success_distance = float(success_distance)
        self.scene_cfg = scene_cfg
        self.width, self.height, self.hfov_deg, self.camera_height = (
            int(width),
            int(height),
            float(hfov_deg),
            float(camera_height),
        )
        self.render_mode = render_mode
        image = gym.spaces.Box(0, 255, (self.height, self.width, 3), np.uint8)
        self.observation_space = gym.spaces.Dict({"rgb": image, "goal_rgb": image})
        self.action_space = gym.spaces.Discrete(NUM_ACTIONS)
        self._next = 0
        self._renderers: OrderedDict = OrderedDict()
        self.episode: Episode | None = None
        self.scene = self.nav = self.field = None
        self.state: AgentState | None = None
        self.path: list[tuple[float, float]] = []
        self._done = True

    # -- episode set-up ---------------------------------------------------------------------
    def _renderer(self, scene) -> Renderer:
        r = self._renderers.get(scene.scene_id)
        if r is None or r.scene is not scene:
            r = Renderer(scene, self.width, self.height, self.hfov_deg, self.camera_height)
            self._renderers[scene.scene_id] = r
            if len(self._renderers) > _SCENE_CACHE_SIZE:
                self._renderers.popitem(last=False)
        return r

    def _pick_episode(self, options: dict | None) -> Episode:
        if options and options.get("episode") is not None:
            ep = options["episode"]
            if not isinstance(ep, Episode):
                raise IgnavError(f"options['episode'] must be an Episode, got {type(ep).__name__}")
            return ep
        if self.episodes is not None:
            ep = self.episodes[self._next % len(self.episodes)]
            self._next += 1
            return ep
        cat = (
            PATH_TYPES[int(self.np_random.integers(len(PATH_TYPES)))],
            DIFFICULTIES[int(self.np_random.integers(len(DIFFICULTIES)))],
        )
        for _ in range(10):  # a small scene may not hold the category: try another scene
            seed = int(self.np_random.integers(0, 2**31))
            scene, nav = load_scene(f"gridhouse/{seed}", self.scene_cfg)
            try:
                return sample_episodes(scene, nav, {cat: 1}, seed=seed)[0]
            except IgnavError:
                continue
        raise IgnavError(
            f"no scene of this scene_cfg holds a {cat[0]}/{cat[1]} episode; use larger scenes"
        )

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start the next (or the given) episode; returns (obs, info)."""
        super().reset(seed=seed)
        ep = self._pick_episode(options)
        if ep.difficulty not in self.step_limits:
            raise IgnavError(f"episode {ep.episode_id!r} has unknown difficulty {ep.difficulty!r}")
        self.scene, self.nav = load_scene(ep.scene_id, self.scene_cfg)
        self.renderer = self._renderer(self.scene)
        self.episode = ep
        self.field = self.nav.distance_field(ep.goal_position)
        self.state = AgentState(
            float(ep.start_position[0]),
            float(ep.start_position[1]),
            heading_index(ep.start_heading),
        )
        self.path = [self.state.position]
        self.num_steps = 0
        self.path_length = 0.0
        self._geodesic = self.field.distance(*self.state.position)
        if not math.isfinite(self._geodesic):
            raise IgnavError(
                f"episode {ep.episode_id!r}: the goal is unreachable from the start in {ep.scene_id}"
            )
        self._distance = self._geodesic
        self._goal_rgb = self.renderer.render(
            ep.goal_position[0], ep.goal_position[1], ep.goal_heading
        )
        self._done = False
        self._collided = False
        self._collision_kind = None
        self._success = False
        return self._obs(), self._info()

    # -- stepping ---------------------------------------------------------------------------
    def step(self, action):
        """Apply one action; returns (obs, reward, terminated, truncated, info)."""
        if self._done:
            raise IgnavError("step() called on a finished episode: call reset() first")
        action = check_action(action)
        prev = self._distance
        self.num_steps += 1
        terminated = False
        if action == STOP:
            terminated = True
            self._collided = False
            self._collision_kind = None
            self._success = bool(success(True, self._distance, self.success_distance))
        else:
            new, self._collided = step_agent(self.nav, self.state, action)
            self._collision_kind = collision_kind(self.nav, self.state) if self._collided else None
            if action == MOVE_FORWARD and not self._collided:
                self.path_length += math.hypot(new.x - self.state.x, new.y - self.state.y)
                self.path.append(new.position)
                self._distance = self.field.distance(new.x, new.y)
            self.state = new
        truncated = not terminated and self.num_steps >= self.step_limits[self.episode.difficulty]
        self._done = terminated or truncated
        reward = (prev - self._distance) - 0.01 + (2.5 if self._success else 0.0)
        return self._obs(), float(reward), terminated, truncated, self._info()

    @property
    def stop_would_succeed(self) -> bool:
        """Whether a STOP now would succeed (geodesic distance below the success distance): what
        the privileged `eval.stop=oracle` rule reads."""
        return bool(success(True, self._distance, self.success_distance))

    def in_stop_region(self, region) -> bool:
        """Whether the agent is in `region` (an `ignav.sim.experts.StopRegion`: geodesic distance
        below its radius, heading within its angle of the goal heading), where the region expert
        labels STOP: what the privileged `eval.stop=oracle_view` rule reads."""
        return in_stop_region(self._distance, self.state.heading, self.episode.goal_heading, region)

    # -- the env protocol's privileged sensors and expert (ignav.sim.protocol) ----------------
    def sensor(self, name: str, **kwargs):
        """The privileged sensor `name` (`ignav.sim.protocol.SENSORS`) in the current state:
        `at_goal` takes `region=` (a StopRegion; the default one otherwise), `step_inputs`
        `names=` (model.inputs) and `seen=` (a bit given for the in-view inputs)."""
        if name == "stop_would_succeed":
            return self.stop_would_succeed
        if name == "at_goal":
            return self.in_stop_region(kwargs.get("region") or StopRegion())
        if name == "goal_overlap":
            return float(env_overlap(self))
        s, (gx, gy) = self.state, self.episode.goal_position
        if name == "goal_visible":
            return bool(in_view(self.scene, s.x, s.y, s.heading, gx, gy, self.hfov_deg))
        if name == "goal_bearing":
            return float(bearing(s.x, s.y, s.heading, gx, gy))
        if name == "step_inputs":
            return env_step_inputs(kwargs.get("names") or [], self, seen=kwargs.get("seen"))
        raise IgnavError(f"GridHouseEnv has no sensor {name!r}; it has {', '.join(SENSORS)}")

    def expert(self, spec: dict | None = None, stop_radius: float = 0.25) -> BoundExpert:
        """The expert of `spec` (data.expert; None: the shortest-path oracle) for the current
        episode, bound to this env's state."""
        return BoundExpert(self, expert_from_spec(spec, self, self.episode, stop_radius))

    @property
    def collided(self) -> bool:
        """Whether the last step's move was blocked (False after reset and after STOP)."""
        return bool(getattr(self, "_collided", False))

    def _obs(self) -> dict:
        s = self.state
        # A copy per call: gymnasium expects fresh arrays (callers keep observations).
        return {"rgb": self.renderer.render(s.x, s.y, s.heading), "goal_rgb": self._goal_rgb.copy()}

    def _info(self) -> dict:
        return {
            "distance_to_goal": self._distance,
            "collided": self._collided,
            "collision_kind": self._collision_kind,  # "wall" | "furniture" | None
            "success": self._success,
            "spl": spl(float(self._success), self._geodesic, self.path_length),
            "soft_spl": soft_spl(self._distance, self._geodesic, self.path_length),
            "num_steps": self.num_steps,
            "path_length": self.path_length,
            "episode_id": self.episode.episode_id,
            "position": self.state.position,  # (x, y), m
            "heading": self.state.heading,  # rad
        }

    def shortest_path(self) -> list[tuple[float, float]]:
        """Shortest path from the episode start to the goal (for top-down plots)."""
        return self.field.shortest_path(self.episode.start_position)

    def render(self):
        """The agent's current RGB view (render_mode "rgb_array")."""
        s = self.state
        return None if s is None else self.renderer.render(s.x, s.y, s.heading)


class BoundExpert:
    """A GridHouse expert (ignav.sim.experts) that reads its env's state: the protocol's
    `Expert`."""

    def __init__(self, env: GridHouseEnv, expert) -> None:
        self.env, self.inner = env, expert

    def next_action(self, collided: bool = False) -> int:
        """The expert's action in the env's current state."""
        return int(self.inner.next_action(self.env.state, collided))

    def reset(self) -> None:
        """Re-plan from the current state."""
        self.inner.reset()


def register() -> None:
    """Register "ignav/GridHouse-v0" with gymnasium (idempotent)."""
    if "ignav/GridHouse-v0" not in gym.registry:
        gym.register(id="ignav/GridHouse-v0", entry_point="ignav.sim.env:GridHouseEnv")


register()
