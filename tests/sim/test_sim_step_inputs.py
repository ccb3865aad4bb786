"""Per-step extra inputs: the goal pose in the agent frame, the previous-collision bit, bad names."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ignav.errors import IgnavError
from ignav.sim.step_inputs import (
    GOAL_POSE_SCALE,
    check_step_inputs,
    env_step_inputs,
    frame_step_inputs,
    goal_pose,
    goal_pose_in_view,
    previous_collided,
    step_input_dim,
    turn_goal_bearing,
)
from ignav.sim.visibility import bearing
from ignav.task import STEP_INPUT_DIMS


def test_goal_pose_is_the_goal_in_the_agents_own_frame():
    # Agent at (1, 1) facing +y (heading pi/2); goal 2 m ahead of it, facing -x (heading pi).
    v = goal_pose(1.0, 1.0, math.pi / 2, 1.0, 3.0, math.pi)
    np.testing.assert_allclose(
        v, [2 / GOAL_POSE_SCALE, 0, 2 / GOAL_POSE_SCALE, 1, 0, 0, 1], atol=1e-6
    )
    # The same goal seen facing +x: it lies 2 m to the left, bearing +90 degrees.
    v = goal_pose(1.0, 1.0, 0.0, 1.0, 3.0, math.pi)
    np.testing.assert_allclose(
        v[:5], [0, 2 / GOAL_POSE_SCALE, 2 / GOAL_POSE_SCALE, 0, 1], atol=1e-6
    )
    np.testing.assert_allclose(v[5:], [-1, 0], atol=1e-6)  # goal heading is opposite the agent's


def test_goal_pose_bearing_agrees_with_visibility_and_broadcasts():
    rng = np.random.default_rng(0)
    x, y, h, gx, gy, gh = rng.uniform(-5, 5, (6, 50))
    v = goal_pose(x, y, h, gx, gy, gh)
    assert v.shape == (50, 7) and v.dtype == np.float32
    b = np.array([bearing(*args) for args in zip(x, y, h, gx, gy)])
    np.testing.assert_allclose(np.arctan2(v[:, 4], v[:, 3]), b, atol=1e-5)
    np.testing.assert_allclose(v[:, 2] * GOAL_POSE_SCALE, np.hypot(gx - x, gy - y), rtol=1e-5)


def test_goal_pose_in_view_is_the_pose_where_visible_and_zeros_elsewhere():
    pose = goal_pose(np.zeros(3), np.zeros(3), np.zeros(3), [2.0, 0.0, -1.0], [0.0, 2.0, 0.0], 0.0)
    out = goal_pose_in_view(pose, [True, False, True])
    assert out.shape == (3, 8) and out.dtype == np.float32
    np.testing.assert_array_equal(out[[0, 2], :7], pose[[0, 2]])
    assert (out[1] == 0).all() and out[:, 7].tolist() == [1.0, 0.0, 1.0]
    # The frame version needs the in-view bits; the pose part equals goal_pose where they are set.
    pos, heading = np.zeros((3, 2), np.float32), np.zeros(3, np.float32)
    goals = np.array([[2.0, 0.0], [0.0, 2.0], [-1.0, 0.0]])
    args = (pos, heading, np.zeros(3, bool), np.arange(3), goals, np.zeros(3))
    np.testing.assert_array_equal(
        frame_step_inputs(["goal_pose_in_view"], *args, in_view=np.array([1, 0, 1], bool)), out
    )
    with pytest.raises(ValueError, match="in-view bit"):
        frame_step_inputs(["goal_pose_in_view"], *args)
    # goal_bearing_in_view keeps (cos, sin) of the bearing and the bit.
    bearing = frame_step_inputs(["goal_bearing_in_view"], *args, in_view=np.array([1, 0, 1], bool))
    np.testing.assert_array_equal(bearing, out[:, [3, 4, 7]])
    np.testing.assert_allclose(bearing[2], [-1, 0, 1], atol=1e-6)  # the goal 1 m behind
    # goal_in_view is the bit alone.
    bit = frame_step_inputs(["goal_in_view"], *args, in_view=np.array([1, 0, 1], bool))
    assert bit.shape == (3, 1) and bit[:, 0].tolist() == [1.0, 0.0, 1.0]


def test_turning_the_bearing_moves_the_goal_about_the_agent_only():
    names = ["collided", "goal_pose", "goal_pose_in_view"]
    ahead = goal_pose(0.0, 0.0, 0.0, 2.0, 0.0, 0.5)  # 2 m straight ahead
    values = np.r_[1.0, ahead, np.zeros(8)]  # the in-view block: out of view
    out = turn_goal_bearing(values, names, math.pi / 2)
    # A quarter turn to the left: the goal now lies 2 m to the left, bearing +90 degrees.
    np.testing.assert_allclose(out[1:8], goal_pose(0.0, 0.0, 0.0, 0.0, 2.0, 0.5), atol=1e-6)
    assert out[0] == 1.0 and (out[8:] == 0).all() and (values[1:8] == ahead).all()
    # A goal in view: the pose blocks and the bearing block turn alike, the in-view bits stay.
    names += ["goal_bearing_in_view"]
    seen = goal_pose_in_view(ahead, True)
    t = turn_goal_bearing(np.r_[0.0, ahead, seen, seen[[3, 4, 7]]], names, 0.3)
    np.testing.assert_allclose(t[8:15], t[1:8])
    np.testing.assert_allclose(t[16:18], t[4:6])
    assert math.isclose(math.atan2(t[5], t[4]), 0.3, abs_tol=1e-6) and t[15] == t[18] == 1.0


def test_previous_collided_shifts_within_episodes_only():
    collided = np.array([1, 0, 1, 1, 0, 1], bool)
    episode = np.array([0, 0, 0, 1, 1, 1])
    # Frame f reads frame f-1 of its own episode; every episode's first frame is False.
    assert previous_collided(collided, episode).tolist() == [0, 1, 0, 0, 1, 0]


def test_frame_inputs_concatenate_in_the_configured_order():
    pos = np.array([[0.0, 0.0], [0.25, 0.0], [1.0, 1.0]], np.float32)
    heading = np.zeros(3, np.float32)
    collided = np.array([True, False, False])
    episode = np.array([0, 0, 1])
    goals, goal_heading = np.array([[2.0, 0.0], [1.0, 2.0]]), np.array([0.0, 1.0])
    out = frame_step_inputs(
        ["collided", "goal_pose"], pos, heading, collided, episode, goals, goal_heading
    )
    assert out.shape == (3, 8) == (3, step_input_dim(["collided", "goal_pose"]))
    assert out[:, 0].tolist() == [0.0, 1.0, 0.0]
    np.testing.assert_allclose(out[2, 1:], goal_pose(1.0, 1.0, 0.0, 1.0, 2.0, 1.0))
    assert frame_step_inputs([], pos, heading, collided, episode, goals, goal_heading).shape == (
        3,
        0,
    )


def test_unknown_or_repeated_input_names_are_one_clear_error():
    assert check_step_inputs(None) == [] and check_step_inputs("collided") == ["collided"]
    with pytest.raises(
        IgnavError,
        match=r"unknown input 'gps'.*goal_pose, goal_pose_in_view, goal_bearing_in_view, goal_in_view, goal_overlap, collided",
    ):
        check_step_inputs(["goal_pose", "gps"])
    with pytest.raises(IgnavError, match=r"eval\.inputs"):
        check_step_inputs(["gps"], "eval.inputs")
    with pytest.raises(IgnavError, match="twice"):
        check_step_inputs(["collided", "collided"])
    assert step_input_dim(list(STEP_INPUT_DIMS)) == sum(STEP_INPUT_DIMS.values()) == 34


def test_env_inputs_follow_the_env_state_and_its_last_collision():
    from ignav.sim.env import GridHouseEnv
    from ignav.sim.episodes import sample_episodes
    from ignav.sim.nav import NavGrid
    from ignav.sim.scenes import make_scene
    from ignav.task import MOVE_FORWARD

    scene = make_scene(200000)
    ep = sample_episodes(scene, NavGrid(scene), {("straight", "easy"): 1}, seed=1)[0]
    env = GridHouseEnv(width=16, height=16)
    env.reset(options={"episode": ep})
    names = ["goal_pose", "collided"]
    first = env_step_inputs(names, env)
    s = env.state
    expect = goal_pose(s.x, s.y, s.heading, *ep.goal_position, ep.goal_heading)
    np.testing.assert_allclose(first[:7], expect)
    assert first[7] == 0.0
    # Walk forward until blocked: the bit is set exactly after a blocked move.
    for _ in range(200):
        _, _, term, trunc, info = env.step(MOVE_FORWARD)
        assert env_step_inputs(names, env)[7] == float(info["collided"])
        if info["collided"] or term or trunc:
            break
    assert info["collided"]


def test_env_in_view_input_follows_the_sight_line_to_the_goal():
    from ignav.sim.env import GridHouseEnv
    from ignav.sim.episodes import sample_episodes
    from ignav.sim.nav import NavGrid
    from ignav.sim.scenes import make_scene
    from ignav.sim.visibility import in_view
    from ignav.task import TURN_LEFT

    scene = make_scene(200000)
    ep = sample_episodes(scene, NavGrid(scene), {("straight", "easy"): 1}, seed=1)[0]
    env = GridHouseEnv(width=16, height=16)
    env.reset(options={"episode": ep})
    seen = []
    for _ in range(12):  # a full turn on the spot: the goal enters and leaves the view
        v = env_step_inputs(["goal_pose_in_view", "goal_bearing_in_view", "goal_in_view"], env)
        s = env.state
        bit = in_view(env.scene, s.x, s.y, s.heading, *ep.goal_position, env.hfov_deg)
        full = goal_pose(s.x, s.y, s.heading, *ep.goal_position, ep.goal_heading)
        np.testing.assert_allclose(v[:8], np.r_[full, 1.0] if bit else np.zeros(8), atol=1e-6)
        np.testing.assert_array_equal(v[8:], v[[3, 4, 7, 7]])
        seen.append(bit)
        env.step(TURN_LEFT)
    assert any(seen) and not all(seen)


def test_env_overlap_input_is_the_goal_views_overlap_bit_unless_told():
    from ignav.sim.env import GridHouseEnv
    from ignav.sim.episodes import sample_episodes
    from ignav.sim.nav import NavGrid
    from ignav.sim.scenes import make_scene
    from ignav.sim.visibility import OVERLAP_SEEN, goal_view_points, view_overlap
    from ignav.task import TURN_LEFT

    scene = make_scene(200000)
    ep = sample_episodes(scene, NavGrid(scene), {("straight", "easy"): 1}, seed=1)[0]
    env = GridHouseEnv(width=16, height=16)
    env.reset(options={"episode": ep})
    points = goal_view_points(scene, *ep.goal_position, ep.goal_heading)
    bits = []
    for _ in range(12):  # a full turn on the spot
        s = env.state
        share = view_overlap(env.scene, s.x, s.y, s.heading, points)
        bit = env_step_inputs(["goal_overlap"], env)[0]
        assert bit == float(share >= OVERLAP_SEEN)
        for told in (True, False):  # a probe's word replaces it
            assert env_step_inputs(["goal_overlap"], env, seen=told)[0] == float(told)
        bits.append(bit)
        env.step(TURN_LEFT)
    assert 0 < np.mean(bits) < 1
