"""Gymnasium env: registration, observations, expert episodes, rewards, limits and bad input."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import ignav.sim  # noqa: F401  (registers the env id)
from ignav.errors import IgnavError
from ignav.sim.agent import collision_kind
from ignav.sim.env import GridHouseEnv
from ignav.sim.episodes import Episode, sample_episodes
from ignav.sim.nav import ShortestPathFollower
from ignav.task import MOVE_FORWARD, STOP, TURN_LEFT


@pytest.fixture(scope="module")
def episodes(scene, nav):
    return sample_episodes(scene, nav, {("straight", "easy"): 2, ("curved", "medium"): 2}, seed=0)


def test_make_and_spaces(episodes):
    env = gym.make("ignav/GridHouse-v0", episodes=episodes)
    obs, info = env.reset(seed=0)
    assert set(obs) == {"rgb", "goal_rgb"}
    for v in obs.values():
        assert v.shape == (128, 128, 3) and v.dtype == np.uint8
    assert env.observation_space.contains(obs)
    assert env.action_space == gym.spaces.Discrete(4)
    assert set(info) >= {
        "distance_to_goal",
        "collided",
        "collision_kind",
        "success",
        "spl",
        "soft_spl",
        "num_steps",
        "path_length",
        "episode_id",
    }
    assert info["episode_id"] == episodes[0].episode_id and info["num_steps"] == 0
    assert info["collision_kind"] is None and not info["collided"]


def test_expert_episode_succeeds_with_habitat_reward(episodes):
    env = GridHouseEnv(episodes)
    for ep in episodes:
        obs, info = env.reset()
        assert env.episode is ep
        expert = ShortestPathFollower(env.nav, ep.goal_position, ep.goal_heading)
        total, n = 0.0, 0
        while True:
            obs, reward, terminated, truncated, info = env.step(expert.next_action(env.state))
            total += reward
            n += 1
            if terminated or truncated:
                break
        assert terminated and not truncated and info["success"]
        assert info["num_steps"] == n and len(env.path) == 1 + round(info["path_length"] / 0.25)
        assert info["spl"] == pytest.approx(
            ep.geodesic_distance / max(ep.geodesic_distance, info["path_length"])
        )
        assert 0.8 < info["spl"] <= 1.0 and info["soft_spl"] > 0.8
        # Reward telescopes: progress - 0.01 per step + 2.5 on success.
        expect = ep.geodesic_distance - info["distance_to_goal"] - 0.01 * n + 2.5
        assert total == pytest.approx(expect)
        # The final view is the goal image: same pose up to the lattice, so the images are close.
        assert np.abs(obs["rgb"].astype(int) - obs["goal_rgb"]).mean() < 40
        with pytest.raises(IgnavError, match="reset"):
            env.step(STOP)
        path = env.shortest_path()
        assert path[0] == ep.start_position and path[-1] == ep.goal_position


def test_truncation_and_failure(episodes):
    env = GridHouseEnv(episodes, step_limits={"easy": 3, "medium": 5, "hard": 5})
    env.reset(options={"episode": episodes[0]})
    for i in range(3):
        _, _, terminated, truncated, info = env.step(TURN_LEFT)
        assert not terminated and truncated == (i == 2)
    assert not info["success"] and info["spl"] == 0.0 and info["path_length"] == 0.0
    env.reset(options={"episode": episodes[0]})
    _, reward, terminated, _, info = env.step(STOP)  # stop at the start, far from the goal
    assert terminated and not info["success"] and reward == pytest.approx(-0.01)


def test_collision_reported(scene, nav):
    # Start next to a wall facing it: walk forward until the move is blocked.
    ep = sample_episodes(scene, nav, {("curved", "easy"): 1}, seed=3)[0]
    env = GridHouseEnv([ep])
    env.reset()
    collided = False
    for _ in range(80):
        before = env.state
        _, _, _, _truncated, info = env.step(MOVE_FORWARD)
        if info["collided"]:
            collided = True
            assert env.state == before
            assert (
                info["collision_kind"] == collision_kind(env.nav, before) in ("wall", "furniture")
            )
            break
        assert info["collision_kind"] is None
    assert collided
    # Turning never collides, so the kind is cleared on the next step.
    assert env.step(TURN_LEFT)[-1]["collision_kind"] is None


def test_same_episode_same_observations(episodes):
    a, b = GridHouseEnv(episodes), GridHouseEnv(episodes)
    oa, _ = a.reset()
    ob, _ = b.reset()
    assert all(np.array_equal(oa[k], ob[k]) for k in oa)
    for act in (MOVE_FORWARD, TURN_LEFT, MOVE_FORWARD):
        oa = a.step(act)[0]
        ob = b.step(act)[0]
        assert np.array_equal(oa["rgb"], ob["rgb"])


@pytest.mark.parametrize("bad", [4, -1, 0.5, "STOP", None])
def test_invalid_actions(episodes, bad):
    env = GridHouseEnv(episodes)
    env.reset()
    with pytest.raises(IgnavError, match="invalid action"):
        env.step(bad)


def test_bad_episodes_and_options(episodes):
    with pytest.raises(IgnavError):
        GridHouseEnv([])
    with pytest.raises(IgnavError, match="step_limits"):
        GridHouseEnv(episodes, step_limits={"easy": 10})
    ep = episodes[0]
    other = Episode(
        ep.episode_id, "mp3d/abc", *[getattr(ep, f) for f in list(Episode.__dataclass_fields__)[2:]]
    )
    with pytest.raises(IgnavError, match="scene id"):
        GridHouseEnv([other]).reset()
    with pytest.raises(IgnavError, match="Episode"):
        GridHouseEnv(episodes).reset(options={"episode": "e0"})


def test_random_episodes_without_a_list():
    env = GridHouseEnv()
    _, info = env.reset(seed=123)
    ep = env.episode
    assert ep.scene_id.startswith("gridhouse/") and math.isfinite(info["distance_to_goal"])
    env2 = GridHouseEnv()
    env2.reset(seed=123)
    assert env2.episode == ep


def test_episode_starting_at_the_goal_counts_as_an_efficient_success(episodes):
    """l = p = 0: STOP at once on the goal is a success with SPL = SoftSPL = 1 (ignav.sim.metrics)."""
    ep = episodes[0]
    at_goal = Episode(
        "at-goal", ep.scene_id, ep.goal_position, ep.goal_heading, ep.goal_position,
        ep.goal_heading, 0.0, 0.0, ep.path_type, ep.difficulty,
    )  # fmt: skip
    env = GridHouseEnv([at_goal])
    _, info = env.reset()
    assert info["distance_to_goal"] == pytest.approx(0.0, abs=1e-9)
    *_, terminated, _, info = env.step(STOP)
    assert terminated and info["success"]
    assert (info["spl"], info["soft_spl"], info["path_length"]) == (1.0, 1.0, 0.0)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"width": -64, "height": -64}, r"image size must be positive integers .*width=-64"),
        ({"width": 0}, "image size"),
        ({"height": 64.5}, "image size"),
        ({"width": "128"}, "image size"),
        ({"width": True}, "image size"),
        ({"hfov_deg": 0.0}, r"hfov_deg must be a number in \[1, 170\]"),
        ({"hfov_deg": "wide"}, "hfov_deg"),
        ({"camera_height": -1.0}, "camera_height"),
        ({"camera_height": float("nan")}, "camera_height"),
        ({"success_distance": 0.0}, "success_distance must be a positive number"),
        ({"success_distance": "1"}, "success_distance"),
        ({"step_limits": {"easy": 10, "medium": 0, "hard": 10}}, "step_limits"),
        ({"step_limits": {"easy": "abc", "medium": 10, "hard": 10}}, "step_limits"),
        ({"episodes": ["e0"]}, "Episode objects"),
        ({"render_mode": "human"}, "render_mode"),
        ({"scene_cfg": {"min_size": 6}}, "SceneConfig"),
    ],
)
def test_bad_env_arguments_give_one_clear_error(kwargs, message):
    # Checked when the env is made, before any space, scene or renderer is built.
    with pytest.raises(IgnavError, match=message) as info:
        GridHouseEnv(**kwargs)
    assert "\n" not in str(info.value)
