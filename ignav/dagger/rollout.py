"""DAgger rollouts: the learner drives, the expert acts with probability β, every state is labelled.

`MixingAgent` wraps an ignav.agent.Agent (whose PolicyInference keeps the context)
for the batched `rollout` loop of ignav.eval.rollout. At every step it asks the expert what it
would do in each env's current state (the label), draws whether the expert acts (probability β,
from the episode's own generator), and records, when the expert acts, that action in the policy's
context (`record_actions`), so the context always holds what was done. Labels:

- `oracle`: the shortest-path follower *from that state* (re-planned at every state, so an arrival
  the learner walked away from is forgotten; along the expert's own path this is the follower
  ignav.collect runs, so β = 1 reproduces collect's trajectories);
- `explorer`: the exploring expert fed every visited state in order, with the previous step's
  collision flag (`observe` + `action`, what ignav.sim.explorer.relabel does for a whole path), so
  each label comes from the map built along the path so far.

`RecordingEnv` wraps each env and keeps, per episode, what the store holds: the view before
acting, the pose, the executed action, whether it was blocked, and the reward.
`rollout_shard` runs one shard of a round (its scenes' fresh episodes) and writes it as a
trajectory store (ignav.data.store) atomically, so a killed round leaves either the whole shard
or nothing.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import torch

from ignav.agent import Agent, eval_settings
from ignav.dagger.rounds import CATEGORIES, round_episodes, round_group
from ignav.data.features_cache import FeatureWriter
from ignav.data.packing import ExpertEpisode, pack_scene
from ignav.data.store import TrajectoryStoreWriter
from ignav.eval.rollout import episode_seed, make_env_factory, rollout
from ignav.io import atomic_dir
from ignav.sim.env import load_scene
from ignav.sim.episodes import save_episodes
from ignav.sim.experts import expert_from_spec
from ignav.sim.scenes import scene_config, scene_id_of

EPISODE_FILE = "episodes.json.gz"
_FIELDS = ("rgb", "position", "heading", "action", "collided", "reward")


class RecordingEnv:
    """An env that records each episode and hands it to `on_done` once it is over (all else delegated).

    A finished episode is handed over when the env starts the next one, or on `flush()`; so only
    the episodes in flight are held in memory. `keep_rgb=False` records no views.
    """

    def __init__(self, env, on_done, keep_rgb: bool = True):
        self.env, self.on_done, self.keep_rgb = env, on_done, keep_rgb
        self.collided = False  # whether the last action was blocked (the agent's bump flag)
        self._log: dict | None = None
        self._obs = None

    def __getattr__(self, name):
        return getattr(self.env, name)

    def flush(self) -> None:
        """Hand over the recorded episode, if any."""
        if self._log is not None and self._log["action"]:
            log, self._log = self._log, None
            self.on_done(log)

    def reset(self, **kwargs):
        self.flush()
        obs, info = self.env.reset(**kwargs)
        self._log = {k: [] for k in _FIELDS}
        self._log.update(goal_rgb=obs["goal_rgb"], episode=self.env.episode, info=info)
        self._obs, self.collided = obs, False
        return obs, info

    def step(self, action):
        state, log = self.env.state, self._log
        if self.keep_rgb:
            log["rgb"].append(self._obs["rgb"])
        log["position"].append(state.position)
        log["heading"].append(state.heading)
        log["action"].append(int(action))
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.collided = bool(info["collided"])
        log["collided"].append(self.collided)
        log["reward"].append(float(reward))
        log["info"] = info
        self._obs = obs
        return obs, reward, terminated, truncated, info


class MixingAgent:
    """The learner with the expert acting with probability β; labels every state.

    Per episode it records `label` (the expert's action), `greedy` (the policy's arg-max action)
    and `by_expert` (whether the expert's action was executed) into `labels[episode_id]`.

    Args:
        learner: an ignav.agent.Agent.
        beta: probability that the expert's action is executed at a step.
        expert: the data.expert settings (kind, stop_radius, explorer settings).
    """

    name = "dagger"
    needs_env = True  # the labels are the expert's in each env's state

    def __init__(self, learner: Agent, beta: float, expert: dict, keep_features: bool = False):
        self.learner, self.beta, self.expert = learner, float(beta), dict(expert)
        self.keep_features = keep_features
        self.experts: dict[int, object] = {}
        self.rngs: dict[int, np.random.Generator] = {}
        self.current: dict[int, dict] = {}
        self.labels: dict[str, dict] = {}
        self._features = None
        if keep_features:
            # The learner encodes every view anyway: keep its features for the store's cache.
            encode = learner.encoder

            def capture(*images):  # (images) per image, (images, goals) for a goal-fused one
                self._features = encode(*images)
                return self._features

            learner.encoder = capture

    @property
    def sensors(self) -> dict:
        return self.learner.sensors  # the learner's privileged observation keys

    @property
    def env_members(self) -> tuple:
        return self.learner.env_members

    def _captured(self) -> np.ndarray:
        return self._features.detach().float().cpu().numpy().astype(np.float16)

    def reset(self, batch) -> None:
        self.learner.reset(batch)
        goals = self._captured() if self.keep_features else None
        radius = float(self.expert.get("stop_radius", 0.25))
        rows = zip(batch["slot"], batch["episode"], batch["seed"], batch["env"], strict=True)
        for i, (slot, ep, seed, env) in enumerate(rows):
            self.experts[slot] = expert_from_spec(self.expert, env, ep, radius)
            self.rngs[slot] = np.random.default_rng([int(seed), 0x62657461])  # "beta"
            log = {"label": [], "greedy": [], "by_expert": [], "features": []}
            log["goal_feature"] = None if goals is None else goals[i]
            self.current[slot] = self.labels[ep.episode_id] = log

    def select_action(self, batch) -> list[int]:
        slots = batch["slot"]
        sampled = self.learner.select_action(batch)
        greedy = self.learner.inference.last_logits.argmax(dim=-1).tolist()
        if self.keep_features:
            for slot, f in zip(slots, self._captured(), strict=True):
                self.current[slot]["features"].append(f)
        actions, overridden = [], []
        for slot, env, a, g in zip(slots, batch["env"], sampled, greedy, strict=True):
            expert = self.experts[slot]
            expert.reset()  # the oracle re-plans from this state; the explorer keeps its map
            label = int(expert.next_action(env.state, bool(getattr(env, "collided", False))))
            by_expert = self.beta > 0 and bool(self.rngs[slot].random() < self.beta)
            log = self.current[slot]
            log["label"].append(label)
            log["greedy"].append(int(g))
            log["by_expert"].append(by_expert)
            if by_expert and label != a:
                overridden.append((slot, label))
            actions.append(label if by_expert else int(a))
        if overridden:
            s, act = zip(*overridden, strict=True)
            self.learner.inference.record_actions(list(s), list(act))
        return actions


def labelled_rollout(
    module, episodes, sim_cfg, expert: dict, beta: float, sampling, batch_size: int, seed: int,
    on_episode, keep_rgb: bool = True, keep_features: bool = False,
):  # fmt: skip
    """Roll out a MixingAgent; `on_episode(log, labels)` gets each finished episode's recording
    (RecordingEnv's fields, `episode`, the final `info`) and its labels; returns the results."""
    settings = eval_settings(
        k=int(sampling["k"]),
        temperature=float(sampling["temperature"]),
        stop=sampling.get("stop"),
        context_length=sampling.get("context_length"),
    )
    learner = Agent.from_config(settings, module, name="dagger")
    agent = MixingAgent(learner, beta, expert, keep_features)
    make, envs = make_env_factory(sim_cfg), []

    def done(log):
        on_episode(log, agent.labels.pop(log["episode"].episode_id))

    def make_env():
        envs.append(RecordingEnv(make(), done, keep_rgb))
        return envs[-1]

    results = rollout(agent, episodes, make_env, batch_size=batch_size, seed=seed)
    for env in envs:
        env.flush()
    return results


class Tally:
    """Counts over labelled episodes: states, arg-max agreement with the label, expert-acted steps."""

    def __init__(self):
        self.steps = self.agree = self.expert_steps = 0

    def add(self, labels: dict) -> None:
        self.steps += len(labels["label"])
        self.agree += int(np.sum(np.equal(labels["label"], labels["greedy"])))
        self.expert_steps += int(np.sum(labels["by_expert"]))

    @property
    def agreement(self) -> float:
        return self.agree / self.steps if self.steps else float("nan")


# ---------------------------------------------------------------------------- one shard
def rollout_shard(task: dict) -> dict:
    """Roll out one shard of a round and write its store atomically; returns its statistics.

    `task`: round, beta, index, count, scene_seeds, quota, data_seed, image_size, sim, expert,
    sampling (k, temperature, stop, context_length), batch_size, seed, ckpt, out, attrs.
    Episodes are written as they finish, into the store's temporary copy (renamed when complete).
    """
    from ignav.eval.checkpoints import load_checkpoint

    torch.set_num_threads(int(task.get("torch_threads", 1)))
    t0 = time.perf_counter()
    _, module = load_checkpoint(task["ckpt"], "cpu")
    scene_cfg = scene_config(task["sim"])
    episodes = []
    for scene_seed in task["scene_seeds"]:
        scene, nav = load_scene(scene_id_of(scene_seed), scene_cfg)
        episodes += round_episodes(
            scene, nav, task["quota"], task["data_seed"], task["round"], scene_seed
        )
    size = int(task["image_size"])
    tally, written = Tally(), []
    with atomic_dir(Path(task["out"])) as tmp:
        attrs = {
            **task["attrs"],
            "shard": {
                "index": task["index"], "count": task["count"], "group": round_group(task["round"]),
            },
            "scene_seeds": list(task["scene_seeds"]),
            "episodes_per_category": task["quota"],
        }  # fmt: skip
        writer = TrajectoryStoreWriter(tmp, size, attrs)

        features = {"frames": [], "goals": []}
        # A frozen encoder's features are cached with the shard; an end-to-end one changes every
        # round, so its rounds train from the frames.
        keep = not module.encoder_trainable

        def on_episode(log, labels):
            tally.add(labels)
            written.append(log["episode"])
            writer_append(writer, log, labels, size)
            if keep:
                features["frames"].append(np.stack(labels["features"]))
                features["goals"].append(labels["goal_feature"])

        results = labelled_rollout(
            module, episodes, task["sim"], task["expert"], task["beta"], task["sampling"],
            int(task["batch_size"]), int(task["seed"]), on_episode, keep_features=keep,
        )  # fmt: skip
        stats = {
            "round": task["round"],
            "shard": task["index"],
            "beta": task["beta"],
            "episodes": len(results),
            "steps": tally.steps,
            "agree": tally.agree,
            "expert_steps": tally.expert_steps,
            "successes": int(sum(r.success for r in results)),
            "collisions": int(sum(r.collisions for r in results)),
        }
        writer.root.attrs["dagger"] = stats
        goal_radius = float(task["sim"].get("success_distance", 1.0))
        save_episodes(tmp / EPISODE_FILE, written, goal_radius=goal_radius)
        writer.finalize()
        if keep:
            # The features the learner computed for these very views (its encoder is the
            # configured one: ignav.dagger.loop checks the keys), cached as ignav.features would.
            enc = module.encoder
            cache = FeatureWriter(tmp, enc.key, enc.dim, enc.fingerprint)
            cache.write("frames", 0, np.concatenate(features["frames"]))
            cache.write("goals", 0, np.stack(features["goals"]))
            cache.finalize()
    return {**stats, "rollout_s": time.perf_counter() - t0}


def writer_append(writer: TrajectoryStoreWriter, log: dict, labels: dict, size: int) -> None:
    """Append one recorded episode (its executed actions and the expert's labels) to a store."""
    f = {k: log[k] for k in _FIELDS}
    f["expert_action"] = labels["label"]
    info = log["info"]
    ep = log["episode"]
    zeros = {c: 0 for c in CATEGORIES}
    kept = [ExpertEpisode(ep, f, info, log["goal_rgb"])]
    packed = pack_scene(0, kept, zeros, zeros, CATEGORIES, size)
    packed["ep/episode_id"] = np.array([ep.episode_id], dtype=np.str_)
    groups = {g: {} for g in ("ep", "frame", "goal")}
    for key, value in packed.items():
        g, _, name = key.partition("/")
        if g in groups:
            groups[g][name] = value
    writer.append(groups["ep"], groups["frame"], groups["goal"])


def shard_done(path: Path, fingerprint: str) -> bool:
    """The shard exists, is complete and was written by this run's configuration."""
    from ignav.data.store import TrajectoryStore
    from ignav.errors import IgnavError

    if not (path / "zarr.json").is_file():
        return False
    try:
        return TrajectoryStore.open(path).attrs.get("fingerprint") == fingerprint
    except IgnavError:
        return False


def shard_seed(seed: int, r: int) -> int:
    """The per-episode RNG base of round r's rollouts (policy sampling and the β draws)."""
    return episode_seed(seed, f"dagger-round-{r}")
