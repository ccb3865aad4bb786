"""Batched online rollouts: agents (learned / expert / random), the FIFO context buffer, top-k sampling.

`rollout` keeps `batch_size` environments stepping together. Every step the agent sees the active
slots at once, so a learned agent encodes all new observations in one encoder call and decodes all
contexts in one policy call. An episode's outcome depends only on that episode: its RNG is seeded from
(seed, episode_id) with a stable hash, never from the batch order or Python's `hash`, so results do not
change with the batch size (up to float differences between batched and unbatched matmuls).

Mixed context lengths (envs reset at different times) are decoded in one call by right-padding the
contexts and reading each row's logits at its own last step; the policies are causal, so the padding
never reaches a real position.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import math
import time
from collections.abc import Callable, Sequence
from typing import Any, Protocol

import numpy as np
import torch

from ignav.errors import IgnavError
from ignav.eval.metrics import classify_failure, nrns_success, soft_spl, spl, success

STOP = 0  # ignav.sim.agent.STOP; kept local so fakes in tests need no simulator
NUM_ACTIONS = 4
BOS = 4  # ignav.models.policy.BOS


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
# FIFO context
# ------------------------------------------------------------------------------------------------


class ContextBuffer:
    """FIFO of the last T observation features and previous actions for B parallel episodes.

    Row i of a slot's context is (o_i, a_{i-1}): the observation and the action taken before it,
    BOS before an episode's first observation. When full, the oldest step drops out and positions
    restart at 0, which is the window the policy was trained on.
    """

    def __init__(self, num_slots: int, context_length: int, dim: int, device="cpu", dtype=None):
        if context_length < 1:
            raise IgnavError(f"context length must be >= 1, got {context_length}")
        self.T = context_length
        self.obs = torch.zeros(num_slots, context_length, dim, device=device, dtype=dtype)
        self.prev = torch.full((num_slots, context_length), BOS, dtype=torch.long, device=device)
        self.length = torch.zeros(num_slots, dtype=torch.long)
        self.last_action = torch.full((num_slots,), BOS, dtype=torch.long)

    def reset(self, slots: Sequence[int]) -> None:
        """Start new episodes in `slots`: empty context, previous action BOS."""
        s = torch.as_tensor(list(slots), dtype=torch.long)
        self.length[s] = 0
        self.last_action[s] = BOS
        self.prev[s.to(self.prev.device)] = BOS

    def push(self, slots: Sequence[int], features: torch.Tensor) -> None:
        """Append one new observation [n, D] per (distinct) slot, paired with its last action."""
        s = torch.as_tensor(list(slots), dtype=torch.long)
        dev = self.obs.device
        full = self.length[s] == self.T
        if bool(full.any()):
            # Shift full windows left by one step: the oldest (o, a) pair leaves the window.
            f = s[full].to(dev)
            self.obs[f] = torch.roll(self.obs[f], -1, dims=1)
            self.prev[f] = torch.roll(self.prev[f], -1, dims=1)
            self.length[s[full]] -= 1
        pos = self.length[s]
        self.obs[s.to(dev), pos.to(dev)] = features.to(self.obs.dtype)
        self.prev[s.to(dev), pos.to(dev)] = self.last_action[s].to(dev)
        self.length[s] += 1

    def record_action(self, slots: Sequence[int], actions: Sequence[int]) -> None:
        """Remember the actions just taken; they pair with the slots' next observations."""
        self.last_action[torch.as_tensor(list(slots), dtype=torch.long)] = torch.as_tensor(
            [int(a) for a in actions], dtype=torch.long
        )

    def context(self, slots: Sequence[int]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Right-padded obs [n,t,D], prev_actions [n,t] and lengths [n] (t = longest context)."""
        s = torch.as_tensor(list(slots), dtype=torch.long)
        lengths = self.length[s]
        t = int(lengths.max())
        dev = s.to(self.obs.device)
        return self.obs[dev, :t], self.prev[dev, :t], lengths


# ------------------------------------------------------------------------------------------------
# Agents
# ------------------------------------------------------------------------------------------------


class Agent(Protocol):
    """A batched agent; slots are indices of the parallel environments."""

    name: str

    def reset(
        self, slots: list[int], episodes: list, obs: list[dict], envs: list, seeds: list[int]
    ):
        """Start the given episodes in the given slots."""

    def act(self, slots: list[int], obs: list[dict], envs: list) -> list[int]:
        """Next action for each active slot."""


def sample_per_episode(
    logits: torch.Tensor, k: int, temperature: float, generators: Sequence[torch.Generator]
) -> list[int]:
    """Top-k sample one action per row, each from its own episode's generator."""
    from ignav.models.policy import sample_action

    logits = logits.float().cpu()
    return [
        int(sample_action(logits[i : i + 1], k, temperature, generator=g)[0])
        for i, g in enumerate(generators)
    ]


class LearnedAgent:
    """A trained policy: FIFO context of encoded observations, top-k sampling (k=1 greedy)."""

    def __init__(
        self,
        module,
        k: int = 2,
        temperature: float = 1.0,
        context_length: int | None = None,
        name: str = "learned",
    ):
        self.module, self.name = module, name
        self.policy = module.policy
        # GCBCModule.encode moves images to the module's device; a bare encoder is called directly.
        self.encoder = getattr(module, "encode", None) or module.encoder
        model_T = int(getattr(self.policy, "context_length", module.context_length))
        self.T = int(context_length) if context_length else int(module.context_length)
        if model_T < self.T:
            raise IgnavError(
                f"context_length={self.T} is larger than the model's {model_T} positions; "
                f"use context_length<={model_T}"
            )
        self.k, self.temperature = int(k), float(temperature)
        if not 1 <= self.k <= NUM_ACTIONS:
            raise IgnavError(f"sampling.k must be in 1..{NUM_ACTIONS}, got {k}")
        if self.temperature <= 0:
            raise IgnavError(f"sampling.temperature must be > 0, got {temperature}")
        self.buffer: ContextBuffer | None = None
        self.goal: torch.Tensor | None = None
        self.generators: dict[int, torch.Generator] = {}
        self.timings = {"encode": 0.0, "decode": 0.0}

    @property
    def device(self) -> torch.device:
        return next(self.policy.parameters()).device

    def _encode(self, images: list[np.ndarray]) -> torch.Tensor:
        t0 = time.perf_counter()
        x = torch.from_numpy(np.stack(images)).to(self.device)
        with torch.no_grad():
            feats = self.encoder(x).float()
        if feats.is_cuda:
            # Kernels run asynchronously; without a sync the encoder's time would show up as decode.
            torch.cuda.synchronize(feats.device)
        self.timings["encode"] += time.perf_counter() - t0
        return feats

    def reset(self, slots, episodes, obs, envs, seeds) -> None:
        """Encode the goals of the new episodes and clear their contexts."""
        feats = self._encode([o["goal_rgb"] for o in obs])
        if self.buffer is None:
            n = len(envs)
            self.buffer = ContextBuffer(n, self.T, feats.shape[1], device=self.device)
            self.goal = torch.zeros(n, feats.shape[1], device=self.device)
        self.goal[torch.as_tensor(slots, device=self.device)] = feats
        self.buffer.reset(slots)
        for slot, s in zip(slots, seeds):
            self.generators[slot] = torch.Generator().manual_seed(s)

    def act(self, slots, obs, envs) -> list[int]:
        """Encode the new observations in one batch, decode all contexts in one batch, sample."""
        feats = self._encode([o["rgb"] for o in obs])
        t0 = time.perf_counter()
        self.buffer.push(slots, feats)
        ctx, prev, lengths = self.buffer.context(slots)
        goal = self.goal[torch.as_tensor(slots, device=self.device)]
        was_training = self.policy.training
        self.policy.eval()
        with torch.no_grad():
            logits = self.policy(goal, ctx, prev)  # [n, t, 4]
        self.policy.train(was_training)
        rows = torch.arange(len(slots), device=logits.device)
        last = logits[rows, (lengths - 1).to(logits.device)]  # [n, 4]
        actions = sample_per_episode(
            last, self.k, self.temperature, [self.generators[s] for s in slots]
        )
        self.buffer.record_action(slots, actions)
        self.timings["decode"] += time.perf_counter() - t0
        return actions


class ExpertAgent:
    """The oracle: the simulator's shortest-path follower towards the goal pose."""

    name = "expert"

    def __init__(self, stop_radius: float | None = None):
        self.stop_radius = stop_radius
        self.followers: dict[int, Any] = {}

    def reset(self, slots, episodes, obs, envs, seeds) -> None:
        """Build one follower per new episode on its env's navigation grid."""
        from ignav.sim.nav import ShortestPathFollower

        kw = {} if self.stop_radius is None else {"stop_radius": self.stop_radius}
        for slot, ep in zip(slots, episodes):
            env = envs[slot]
            self.followers[slot] = ShortestPathFollower(
                env.nav, tuple(ep.goal_position), ep.goal_heading, **kw
            )

    def act(self, slots, obs, envs) -> list[int]:
        """The follower's next action from each env's current state."""
        return [int(self.followers[s].next_action(envs[s].state)) for s in slots]


class RandomAgent:
    """Uniformly random actions (STOP included, as in habitat-lab's RandomAgent)."""

    name = "random"

    def __init__(self):
        self.rngs: dict[int, np.random.Generator] = {}

    def reset(self, slots, episodes, obs, envs, seeds) -> None:
        """One seeded generator per new episode."""
        for slot, s in zip(slots, seeds):
            self.rngs[slot] = np.random.default_rng(s)

    def act(self, slots, obs, envs) -> list[int]:
        """One uniform action per slot."""
        return [int(self.rngs[s].integers(NUM_ACTIONS)) for s in slots]


# ------------------------------------------------------------------------------------------------
# The rollout loop
# ------------------------------------------------------------------------------------------------


def make_env_factory(sim_cfg) -> Callable[[], Any]:
    """A factory of GridHouseEnv built from the `sim` config group."""
    import inspect

    from ignav.sim.env import GridHouseEnv
    from ignav.sim.scenes import scene_config

    if hasattr(sim_cfg, "_metadata"):  # a DictConfig: plain containers for the frozen dataclasses
        from omegaconf import OmegaConf

        sim_cfg = OmegaConf.to_container(sim_cfg, resolve=True)
    cfg = dict(sim_cfg or {})
    if "step_limits" in cfg:
        cfg["step_limits"] = {k: int(v) for k, v in dict(cfg["step_limits"]).items()}
    # The sim config also holds keys other tools read (agent_radius...); pass what the env takes.
    accepted = inspect.signature(GridHouseEnv).parameters
    kwargs = {k: v for k, v in cfg.items() if k in accepted}
    # Stores collected with `sim.scene.*` overrides must replay in the same scenes.
    kwargs["scene_cfg"] = scene_config(cfg)
    return lambda: GridHouseEnv(**kwargs)


@dataclasses.dataclass
class _Slot:
    index: int  # position of the episode in the input list
    episode: Any
    actions: list
    collided: list
    frames: list | None
    last_info: dict


def rollout(
    agent: Agent,
    episodes: Sequence,
    make_env: Callable[[], Any],
    batch_size: int = 8,
    seed: int = 0,
    success_distance: float = 1.0,
    nrns_radius: float = 1.0,
    record: set[str] | None = None,
    frame_fn: Callable[[Any, dict], np.ndarray] | None = None,
    progress: bool = False,
    timings: dict | None = None,
) -> list[EpisodeResult]:
    """Run every episode to STOP or its step limit with `batch_size` envs; results in input order.

    `record` names episode ids whose frames are kept: `frame_fn(env, obs)` turns each step into a
    picture (default: the egocentric RGB).
    """
    if batch_size < 1:
        raise IgnavError(f"batch_size must be >= 1, got {batch_size}")
    episodes = list(episodes)
    record = set(record or ())
    frame_fn = frame_fn or (lambda env, obs: obs["rgb"])
    envs = [make_env() for _ in range(min(batch_size, len(episodes)))]
    results: list[EpisodeResult | None] = [None] * len(episodes)
    slots: dict[int, _Slot] = {}
    obs: dict[int, dict] = {}
    pending = iter(enumerate(episodes))
    sim_time = 0.0
    steps = 0
    bar = None
    if progress:
        from tqdm import tqdm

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
            slots[s] = _Slot(i, ep, [], [], [frame_fn(envs[s], o)] if keep else None, info)
            started.append(s)
            eps.append(ep)
            seeds.append(episode_seed(seed, ep.episode_id))
        if started:
            agent.reset(started, eps, [obs[s] for s in started], envs, seeds)

    start(list(range(len(envs))))
    while slots:
        active = sorted(slots)
        actions = agent.act(active, [obs[s] for s in active], envs)
        finished = []
        t0 = time.perf_counter()
        for s, a in zip(active, actions):
            slot = slots[s]
            o, _, terminated, truncated, info = envs[s].step(int(a))
            obs[s] = o
            slot.actions.append(int(a))
            slot.collided.append(bool(info.get("collided", False)))
            slot.last_info = info
            if slot.frames is not None:
                slot.frames.append(frame_fn(envs[s], o))
            if terminated or truncated:
                results[slot.index] = _finish(
                    envs[s], slot, bool(truncated) and not terminated, success_distance, nrns_radius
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


def _finish(env, slot: _Slot, truncated: bool, success_distance: float, nrns_radius: float):
    ep, info = slot.episode, slot.last_info
    called_stop = bool(slot.actions) and slot.actions[-1] == STOP and not truncated
    d = float(info["distance_to_goal"])
    state = env.state
    final_euclid = math.dist((state.x, state.y), tuple(ep.goal_position))
    path = [tuple(map(float, p)) for p in getattr(env, "path", [])]
    path_length = float(info.get("path_length", _length(path)))
    s = float(success(called_stop, d, success_distance))
    return EpisodeResult(
        episode_id=ep.episode_id,
        scene_id=ep.scene_id,
        path_type=ep.path_type,
        difficulty=ep.difficulty,
        geodesic_distance=float(ep.geodesic_distance),
        success=s,
        spl=float(spl(s, ep.geodesic_distance, path_length)),
        soft_spl=float(soft_spl(d, ep.geodesic_distance, path_length)),
        nrns_success=float(nrns_success(final_euclid, nrns_radius)),
        distance_to_goal=d,
        final_euclidean=final_euclid,
        collisions=int(sum(slot.collided)),
        episode_length=len(slot.actions),
        path_length=path_length,
        called_stop=called_stop,
        truncated=truncated,
        failure=classify_failure(bool(s), called_stop, slot.actions, slot.collided),
        actions=slot.actions,
        path=path,
        frames=slot.frames,
        episode=ep,
    )


def _length(path) -> float:
    return float(sum(math.dist(a, b) for a, b in itertools.pairwise(path)))
