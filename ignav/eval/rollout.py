"""Batched online rollouts: agents (learned / expert / random) stepping `batch_size` environments.

`rollout` keeps `batch_size` environments stepping together. Every step the agent sees the active
slots at once, so a learned agent (ignav.agent.Agent) encodes all new observations in one encoder call and its
inference object (ignav.models.inference.PolicyInference: FIFO context, action rule) decodes all
contexts in one policy call. The loop hands agents batches of observation dicts and fills in the
privileged sensors an agent names (`sensors`), read from each env through the env protocol. An episode's outcome depends only on that episode: its RNG is seeded
from (seed, episode_id) with a stable hash, never from the batch order or Python's `hash`, so
results do not change with the batch size (up to float differences between batched and unbatched
matmuls).

Results report the env's own measures (its final `info`: success, SPL, SoftSPL, distance and path
length, defined in ignav.sim.metrics); this module only adds what the env does not track per
episode (NRNS success from the final euclidean distance, the closest the agent came to the goal,
collisions counted per kind - walls and furniture -, whether the goal view is blank, and the
failure taxonomy of ignav.eval.metrics).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol

import numpy as np
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from ignav.agent import Agent, eval_settings
from ignav.errors import IgnavError
from ignav.eval.metrics import classify_failure
from ignav.sim.metrics import nrns_success
from ignav.sim.protocol import OBSERVATION_KEYS, env_class, make_env
from ignav.sim.views import blank_view
from ignav.task import MOVE_FORWARD, NUM_ACTIONS, STOP, TURN_LEFT, TURN_RIGHT

MOVES = (MOVE_FORWARD, TURN_LEFT, TURN_RIGHT)  # every action but STOP


def episode_seed(seed: int, episode_id: str) -> int:
    """A 63-bit seed from (seed, episode_id) that is stable across processes and batch orders."""
    digest = hashlib.sha256(f"{int(seed)}:{episode_id}".encode()).digest()
    return int.from_bytes(digest[:8], "little") & ((1 << 63) - 1)


@dataclasses.dataclass
class EpisodeResult:
    """Everything measured in one rollout episode (frames only for recorded episodes)."""

    episode_id: str
    scene_id: str
    path_type: str
    difficulty: str
    geodesic_distance: float
    success: float
    spl: float
    soft_spl: float
    nrns_success: float
    distance_to_goal: float
    final_euclidean: float
    collisions: int
    wall_collisions: int
    furniture_collisions: int
    min_distance_to_goal: float  # the least distance_to_goal at any step, the start included
    blank_goal: bool  # the goal image is mostly one flat surface (ignav.sim.views.blank_view)
    episode_length: int
    path_length: float
    called_stop: bool
    truncated: bool
    failure: str | None
    actions: list[int]
    path: list[tuple[float, float]]
    frames: list[np.ndarray] | None = None
    episode: Any = dataclasses.field(default=None, repr=False)

    def to_json(self) -> dict[str, Any]:
        """A JSON-serialisable dict of every field except the frames and the episode object."""
        skip = ("frames", "episode")
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name not in skip}
        d["actions"] = list(self.actions)
        d["path"] = [[round(float(x), 4), round(float(y), 4)] for x, y in self.path]
        return d


# ------------------------------------------------------------------------------------------------
# Agents
# ------------------------------------------------------------------------------------------------


class RolloutAgent(Protocol):
    """What `rollout` steps: a batched agent (ignav.agent.Agent, the baselines below, DAgger's
    mixing agent). Batches are dicts of equal-length lists, one entry per episode: `slot` (the env
    it runs in), the observation keys (`rgb`, `goal_rgb`), at reset `seed` (the episode's RNG
    seed) and `episode`, and every key of the agent's `sensors` (obs key -> the env protocol's
    sensor name and keyword arguments, read from each env after every step) and, at reset, of its
    `env_members` (env protocol members, e.g. `hfov_deg`). An agent with `needs_env = True` (the
    expert, DAgger's labeller) also gets `env`, the envs themselves."""

    name: str

    def reset(self, batch: dict) -> None:
        """Start the batch's episodes in their slots."""

    def select_action(self, batch: dict) -> list[int]:
        """Next action for each row."""


class LearnedAgent(Agent):
    """The learned agent under its former keyword constructor and (slots, obs, envs) calls, for
    callers written before ignav.agent (experiments/): it is built by `Agent.from_config`, and
    its old-style calls read the sensors from the envs it is handed."""

    def __init__(self, module, name: str = "learned", **settings):
        """`settings`: `eval_settings`' names (k, temperature, context_length, stop, stop_head,
        stop_prob, stop_detector, inputs, bearing_noise_deg, ...; None or absent: the default)."""
        ev = eval_settings(**settings)
        self.__dict__.update(Agent.from_config(ev, module, name=name).__dict__)

    def reset(self, slots, episodes=None, obs=None, envs=None, seeds=None) -> None:
        if isinstance(slots, Mapping):
            return super().reset(slots)
        return super().reset(_batch(self, slots, obs, envs, seeds=seeds, episodes=episodes))

    def act(self, slots, obs, envs) -> list[int]:
        """Old-style `select_action`: the sensors read from `envs`."""
        return self.select_action(_batch(self, slots, obs, envs))


def _batch(agent, slots, obs, envs, seeds=None, episodes=None) -> dict:
    """The batch of `slots` (their observations `obs`, in order) that `agent` reads: at reset
    (`seeds` given) its `env_members`, at a step its `sensors`, read from `envs` by slot."""
    batch: dict = {"slot": list(slots)}
    for key in OBSERVATION_KEYS:
        if all(key in o for o in obs):
            batch[key] = [o[key] for o in obs]
    if seeds is not None:
        batch["seed"], batch["episode"] = list(seeds), list(episodes or [None] * len(slots))
        for key in getattr(agent, "env_members", ()):
            batch[key] = [getattr(envs[s], key) for s in slots]
    else:
        for key, (name, kw) in getattr(agent, "sensors", {}).items():
            batch[key] = [envs[s].sensor(name, **kw) for s in slots]
    if getattr(agent, "needs_env", False):
        batch["env"] = [envs[s] for s in slots]
    return batch


class _OldStyle:
    """A rollout agent of the former protocol (`reset(slots, episodes, obs, envs, seeds)`,
    `act(slots, obs, envs)`; experiments/' wrappers) seen through the batch protocol."""

    def __init__(self, agent, envs: list):
        self.agent, self.envs, self.name = agent, envs, getattr(agent, "name", "")

    @staticmethod
    def _obs(batch) -> list[dict]:
        return [dict(zip(OBSERVATION_KEYS, o)) for o in zip(batch["rgb"], batch["goal_rgb"])]

    def reset(self, batch) -> None:
        slots, obs = batch["slot"], self._obs(batch)
        self.agent.reset(slots, batch["episode"], obs, self.envs, batch["seed"])

    def select_action(self, batch) -> list[int]:
        return self.agent.act(batch["slot"], self._obs(batch), self.envs)


class ExpertAgent:
    """The oracle: the env's shortest-path expert towards the goal pose (`env.expert()`)."""

    name = "expert"
    needs_env = True  # it asks each env for its expert (`env.expert()`)

    def __init__(self, stop_radius: float | None = None):
        self.stop_radius = stop_radius
        self.followers: dict[int, Any] = {}

    def reset(self, batch) -> None:
        """Ask each new episode's env for its oracle expert."""
        kw = {} if self.stop_radius is None else {"stop_radius": self.stop_radius}
        for slot, env in zip(batch["slot"], batch["env"], strict=True):
            self.followers[slot] = env.expert(**kw)

    def select_action(self, batch) -> list[int]:
        """The expert's next action in each env's current state."""
        return [int(self.followers[s].next_action()) for s in batch["slot"]]


class RandomAgent:
    """Uniformly random actions: STOP included (as in habitat-lab's RandomAgent) or never.

    With STOP among the four actions an episode stops after about four steps, so its figures say
    little; `stop=False` draws uniformly among the three moves and never stops, so every episode
    runs to its step limit and its SPL, SoftSPL and final distance show how far chance walks.

    Args:
        stop: whether STOP is one of the actions drawn.
        name: the agent's label.
    """

    def __init__(self, stop: bool = True, name: str | None = None):
        self.stop = bool(stop)
        self.name = name or ("random" if self.stop else "random_no_stop")
        self.actions = tuple(range(NUM_ACTIONS)) if self.stop else MOVES
        self.rngs: dict[int, np.random.Generator] = {}

    def reset(self, batch) -> None:
        """One seeded generator per new episode."""
        for slot, s in zip(batch["slot"], batch["seed"]):
            self.rngs[slot] = np.random.default_rng(s)

    def select_action(self, batch) -> list[int]:
        """One uniform action per slot."""
        n = len(self.actions)
        return [int(self.actions[self.rngs[s].integers(n)]) for s in batch["slot"]]


# ------------------------------------------------------------------------------------------------
# The rollout loop
# ------------------------------------------------------------------------------------------------


def make_env_factory(sim_cfg) -> Callable[[], Any]:
    """A factory of the env the `sim` config group names (`_target_`; GridHouse without one)."""
    if isinstance(sim_cfg, DictConfig):  # plain containers for the frozen dataclasses
        sim_cfg = OmegaConf.to_container(sim_cfg, resolve=True)
    cfg = dict(sim_cfg or {})
    env_class(cfg)  # a bad `_target_` is refused here, before any rollout
    return lambda: make_env(cfg)


@dataclasses.dataclass
class _Slot:
    index: int  # position of the episode in the input list
    episode: Any
    actions: list
    collided: list
    collision_kinds: list
    min_distance: float
    path: list  # positions: the start, then each one a step moved to
    blank_goal: bool
    frames: list | None
    last_info: dict


def rollout(
    agent: RolloutAgent,
    episodes: Sequence,
    make_env: Callable[[], Any],
    batch_size: int = 8,
    seed: int = 0,
    nrns_radius: float = 1.0,
    record: set[str] | None = None,
    frame_fn: Callable[[Any, dict], np.ndarray] | None = None,
    progress: bool = False,
    timings: dict | None = None,
) -> list[EpisodeResult]:
    """Run every episode to STOP or its step limit with `batch_size` envs; results in input order.

    The envs are read through the env protocol only (ignav.sim.protocol, docs/ENV_PROTOCOL.md):
    each step's `info` carries the env's measures (distance_to_goal, success, spl, soft_spl,
    path_length, collided, collision_kind, position); success therefore uses the env's own
    success distance, and so does the failure taxonomy (the env's `success_distance`). `nrns_radius` is the NRNS success radius (euclidean, no STOP needed).
    `record` names episode ids whose frames are kept: `frame_fn(env, obs)` turns each step into a
    picture (default: the egocentric RGB).
    """
    if batch_size < 1:
        raise IgnavError(f"batch_size must be >= 1, got {batch_size}")
    episodes = list(episodes)
    record = set(record or ())
    frame_fn = frame_fn or (lambda env, obs: obs["rgb"])
    envs = [make_env() for _ in range(min(batch_size, len(episodes)))]
    if not hasattr(agent, "select_action"):
        agent = _OldStyle(agent, envs)
    results: list[EpisodeResult | None] = [None] * len(episodes)
    slots: dict[int, _Slot] = {}
    obs: dict[int, dict] = {}
    pending = iter(enumerate(episodes))
    sim_time = 0.0
    steps = 0
    bar = None
    if progress:
        bar = tqdm(total=len(episodes), desc=f"rollout {getattr(agent, 'name', '')}", unit="ep")

    def start(free: list[int]) -> None:
        nonlocal sim_time
        started, eps, seeds = [], [], []
        for s in free:
            nxt = next(pending, None)
            if nxt is None:
                continue
            i, ep = nxt
            t0 = time.perf_counter()
            o, info = envs[s].reset(options={"episode": ep})
            sim_time += time.perf_counter() - t0
            obs[s] = o
            keep = ep.episode_id in record
            frames = [frame_fn(envs[s], o)] if keep else None
            d0 = float(info.get("distance_to_goal", math.inf))
            blank = blank_view(o["goal_rgb"])
            path = [tuple(info["position"])]
            slots[s] = _Slot(i, ep, [], [], [], d0, path, blank, frames, info)
            started.append(s)
            eps.append(ep)
            seeds.append(episode_seed(seed, ep.episode_id))
        if started:
            agent.reset(_batch(agent, started, [obs[s] for s in started], envs, seeds, eps))

    start(list(range(len(envs))))
    while slots:
        active = sorted(slots)
        actions = agent.select_action(_batch(agent, active, [obs[s] for s in active], envs))
        finished = []
        t0 = time.perf_counter()
        for s, a in zip(active, actions):
            slot = slots[s]
            o, _, terminated, truncated, info = envs[s].step(int(a))
            obs[s] = o
            slot.actions.append(int(a))
            slot.collided.append(bool(info.get("collided", False)))
            slot.collision_kinds.append(info.get("collision_kind"))
            slot.min_distance = min(slot.min_distance, float(info["distance_to_goal"]))
            if tuple(info["position"]) != slot.path[-1]:
                slot.path.append(tuple(info["position"]))
            slot.last_info = info
            if slot.frames is not None:
                slot.frames.append(frame_fn(envs[s], o))
            if terminated or truncated:
                results[slot.index] = _finish(
                    envs[s], slot, bool(truncated) and not terminated, nrns_radius
                )
                finished.append(s)
        sim_time += time.perf_counter() - t0
        steps += len(active)
        for s in finished:
            del slots[s]
        if bar is not None and finished:
            bar.update(len(finished))
        start(finished)
    if bar is not None:
        bar.close()
    if timings is not None:
        timings["sim"] = timings.get("sim", 0.0) + sim_time
        timings["steps"] = timings.get("steps", 0) + steps
    return results  # type: ignore[return-value]


def _finish(env, slot: _Slot, truncated: bool, nrns_radius: float) -> EpisodeResult:
    """The episode's result: the env's measures from its last info, plus what only we track."""
    ep, info = slot.episode, slot.last_info
    called_stop = bool(slot.actions) and slot.actions[-1] == STOP and not truncated
    final_euclid = math.dist(tuple(info["position"]), tuple(ep.goal_position))
    succeeded = float(info["success"])
    return EpisodeResult(
        episode_id=ep.episode_id,
        scene_id=ep.scene_id,
        path_type=ep.path_type,
        difficulty=ep.difficulty,
        geodesic_distance=float(ep.geodesic_distance),
        success=succeeded,
        spl=float(info["spl"]),
        soft_spl=float(info["soft_spl"]),
        nrns_success=nrns_success(final_euclid, nrns_radius),
        distance_to_goal=float(info["distance_to_goal"]),
        final_euclidean=final_euclid,
        collisions=int(sum(slot.collided)),
        wall_collisions=sum(k == "wall" for k in slot.collision_kinds),
        furniture_collisions=sum(k == "furniture" for k in slot.collision_kinds),
        min_distance_to_goal=slot.min_distance,
        blank_goal=slot.blank_goal,
        episode_length=len(slot.actions),
        path_length=float(info["path_length"]),
        called_stop=called_stop,
        truncated=truncated,
        failure=classify_failure(
            bool(succeeded),
            called_stop,
            slot.actions,
            slot.collided,
            distance_to_goal=float(info["distance_to_goal"]),
            min_distance_to_goal=slot.min_distance,
            success_distance=float(env.success_distance),
        ),
        actions=slot.actions,
        path=[tuple(map(float, p)) for p in slot.path],
        frames=slot.frames,
        episode=ep,
    )
