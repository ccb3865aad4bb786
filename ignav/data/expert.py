"""Expert episodes of one scene: sample episodes to the quotas, run the expert, replace failures.

Per scene: sample `episodes_per_category` episodes for each (path type, difficulty) with the
simulator's sampler, run the expert on each (`data.expert.kind`: the shortest-path oracle or the
exploring expert, ignav.sim.experts) (with optional exploration noise: a
random non-STOP action with probability `data.expert.noise`, after which the expert re-plans from
wherever it ended up), and keep the successful ones. Failed episodes are counted and replaced by
fresh samples (a few rounds at most), so every category meets its quota whenever the expert can
(`data.expert.keep_failed=true` keeps them instead, with expert_success false). Each frame is the
view *before* acting, the action taken, the expert's label in that state, the pose, whether the
action was blocked, and the env's Habitat reward for it.

Everything random is seeded from (data.seed, scene seed), so a scene's episodes do not depend on
the worker count or order.
"""

from __future__ import annotations

import logging

import numpy as np

from ignav.data.packing import ExpertEpisode, pack_scene
from ignav.errors import IgnavError
from ignav.sim.env import load_scene
from ignav.sim.episodes import sample_episodes
from ignav.sim.protocol import NavEnv
from ignav.sim.protocol import make_env as make_sim_env
from ignav.sim.scenes import scene_config, scene_id_of
from ignav.task import DIFFICULTIES, MOVE_FORWARD, PATH_TYPES, TURN_LEFT, TURN_RIGHT

log = logging.getLogger(__name__)
RESAMPLE_ROUNDS = 5  # rounds of fresh samples that replace failed expert episodes


def make_env(spec: dict) -> NavEnv:
    """The env a collection spec describes (its sim settings, `sim._target_`'s backend: GridHouse
    without one; square images of the dataset's size)."""
    size = spec["image_size"]
    return make_sim_env(spec["sim"], width=size, height=size)


def run_expert(
    env,
    episode,
    noise: float,
    rng: np.random.Generator,
    stop_radius: float = 0.25,
    spec: dict | None = None,
):
    """Roll the expert (`spec`: data.expert; None: the oracle) out on one episode, reading the env
    through the env protocol (ignav.sim.protocol): its observations, info and `env.expert`.

    Returns (per-frame dict of lists, final info, goal rgb).
    """
    obs, info = env.reset(options={"episode": episode})
    follower = env.expert(spec, stop_radius)
    collided = False
    frames = {k: [] for k in ("rgb", "action", "expert_action", "position", "heading")}
    frames.update(collided=[], reward=[])
    random_actions = (MOVE_FORWARD, TURN_LEFT, TURN_RIGHT)  # never STOP: that would end the episode
    while True:
        expert = follower.next_action(collided)
        action = expert
        if noise > 0 and rng.random() < noise:
            action = random_actions[int(rng.integers(len(random_actions)))]
            follower.reset()  # re-plan from the perturbed state, even if it had arrived
        frames["rgb"].append(obs["rgb"])
        frames["position"].append(tuple(info["position"]))  # the pose before acting
        frames["heading"].append(info["heading"])
        frames["expert_action"].append(expert)
        frames["action"].append(action)
        obs, reward, terminated, truncated, info = env.step(action)
        collided = info["collided"]
        frames["collided"].append(collided)
        frames["reward"].append(reward)
        if terminated or truncated:
            return frames, info, obs["goal_rgb"]


def _scene_rngs(seed: int, scene_seed: int) -> tuple[int, np.random.SeedSequence]:
    ss = np.random.SeedSequence([seed, scene_seed, 0x636F6C6C])  # "coll"
    sample_seed = int(ss.generate_state(1)[0])
    return sample_seed, ss


def episode_seed(seed: int, scene_seed: int) -> int:
    """The `sample_episodes` seed of a scene's first sampling round for dataset seed `seed`: the
    episodes a collect of that scene starts from (later rounds only replace failed ones)."""
    return _scene_rngs(seed, scene_seed)[0]


def collect_scene(spec: dict, scene_seed: int) -> dict[str, np.ndarray]:
    """Expert episodes of one scene as flat arrays (episode columns, frames, goals, attempt counts)."""
    env = make_env(spec)
    # The episodes are GridHouse's: sampled in its procedural scene of this seed.
    scene, nav = load_scene(scene_id_of(scene_seed), scene_config(spec["sim"]))
    sample_seed, ss = _scene_rngs(spec["seed"], scene_seed)
    noise_rngs = ss.spawn(1)[0]
    categories = [(p, d) for p in PATH_TYPES for d in DIFFICULTIES]
    need = {c: spec["quota"] for c in categories}
    attempts = {c: 0 for c in categories}
    successes = {c: 0 for c in categories}
    kept: list[ExpertEpisode] = []
    seen = set()
    for rnd in range(RESAMPLE_ROUNDS):
        quotas = {c: n for c, n in need.items() if n > 0}
        if not quotas:
            break
        try:
            episodes = sample_episodes(scene, nav, quotas, seed=sample_seed + rnd)
        except IgnavError as err:
            raise IgnavError(
                f"{err}; in this config those are data.episodes_per_category.{spec['split']} "
                "and sim.scene.min_size/max_size"
            ) from None
        for ep in episodes:
            pair = (ep.start_position, ep.start_heading, ep.goal_position, ep.goal_heading)
            if pair in seen:  # a later round may redraw an episode that already failed
                continue
            seen.add(pair)
            rng = np.random.default_rng(noise_rngs.spawn(1)[0])
            frames, info, goal_rgb = run_expert(
                env, ep, float(spec["expert"]["noise"]), rng, spec["expert"]["stop_radius"],
                spec["expert"],
            )  # fmt: skip
            cat = ep.category
            attempts[cat] += 1
            successes[cat] += bool(info["success"])
            if info["success"] or spec["expert"]["keep_failed"]:
                kept.append(ExpertEpisode(ep, frames, info, goal_rgb))
                need[cat] -= 1
    short = {c: n for c, n in need.items() if n > 0}
    if short and not spec["expert"]["keep_failed"]:
        what = ", ".join(f"{p}/{d}: {n} short" for (p, d), n in short.items())
        log.warning("%s: the expert failed too often to fill the quotas (%s)", scene.scene_id, what)
    # Fixed order (category, then sampling order) so results never depend on timing.
    order = {c: i for i, c in enumerate(categories)}
    kept.sort(key=lambda item: order[item.episode.category])
    return pack_scene(scene_seed, kept, attempts, successes, categories, spec["image_size"])
