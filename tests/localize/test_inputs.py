"""A localiser's and a tracker's goal as policy inputs, the tracker's replay along stored episodes,
and the cache of a store's estimates."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from ignav.localize.base import Camera, GoalEstimate
from ignav.localize.cache import frame_estimates, localizer_settings, settings_key
from ignav.localize.inputs import estimate_inputs, frame_camera_rows, tracked_inputs
from ignav.localize.tracker import GoalTracker, replay
from ignav.sim.agent import AgentState, step_agent
from ignav.sim.env import load_scene
from ignav.sim.step_inputs import goal_pose, goal_pose_in_view
from ignav.sim.visibility import bearing
from ignav.task import MOVE_FORWARD, TURN_LEFT, TURN_RIGHT


def _est(in_view, bearing_, range_, conf, heading):
    a = [np.atleast_1d(np.asarray(v, float)) for v in (in_view, bearing_, range_, conf, heading)]
    return GoalEstimate(*a)


def test_goal_estimate_rows_by_hand():
    rows = estimate_inputs(_est([0.4, 0.7], [math.pi / 6, 0.3], [math.e, np.nan], [0.5, 0.0], 0))
    np.testing.assert_allclose(rows[0], [0.4, math.sqrt(3) / 2, 0.5, 1.0, 0.5], atol=1e-6)
    np.testing.assert_allclose(rows[1], [0.7, 1.0, 0.0, 0.0, 0.0])  # no fix: nothing but the score
    assert rows.dtype == np.float32


def test_an_exact_track_gives_the_simulators_goal_pose_through_moves_and_turns():
    _, nav = load_scene("gridhouse/100000")
    rng = np.random.default_rng(4)
    x, y = nav.standable_points()[rng.integers(1000)]
    state = AgentState(float(x), float(y), 0)
    gx, gy, gh = x + 1.5, y - 0.5, 2.0
    tracker = GoalTracker(1)
    b = bearing(state.x, state.y, state.heading, gx, gy)
    rel = gh - state.heading
    tracker.update(_est(1.0, b, math.hypot(gx - x, gy - y), 1.0, rel))
    for _ in range(60):
        action = int(rng.choice([MOVE_FORWARD, TURN_LEFT, TURN_RIGHT]))
        state, collided = step_agent(nav, state, action)
        tracker.move([action], [collided])
        tracker.since_fix[:] = 0
        h = state.heading
        want = goal_pose(state.x, state.y, h, gx, gy, gh)
        got = tracked_inputs(["goal_pose"], tracker.goal())[0]
        np.testing.assert_allclose(got, want, atol=1e-5)
        ahead = abs(bearing(state.x, state.y, h, gx, gy)) <= math.radians(45)
        got_v = tracked_inputs(["goal_pose_in_view"], tracker.goal())[0]
        np.testing.assert_allclose(got_v, goal_pose_in_view(want, ahead), atol=1e-5)


def test_no_track_gives_zeros():
    goal = GoalTracker(2).goal()
    rows = tracked_inputs(["goal_pose", "goal_pose_in_view", "goal_in_view"], goal)
    assert rows.shape == (2, 16) and not rows.any()
    with pytest.raises(ValueError, match="only the goal inputs"):
        tracked_inputs(["collided"], goal)


def test_replay_steps_each_episode_as_a_tracker_would_online():
    rng = np.random.default_rng(0)
    lengths = [5, 3, 7]
    episode = np.repeat(np.arange(3), lengths)
    n = len(episode)
    actions = rng.choice([MOVE_FORWARD, TURN_LEFT, TURN_RIGHT], n)
    collided = rng.random(n) < 0.2
    est = _est(
        rng.random(n), rng.uniform(-0.7, 0.7, n), rng.uniform(0.5, 3, n),
        np.where(rng.random(n) < 0.5, 0.9, 0.0), rng.uniform(-3, 3, n),
    )  # fmt: skip
    got = replay(est, episode, actions, collided)
    start = 0
    for length in lengths:
        tracker = GoalTracker(1)
        for t in range(length):
            f = start + t
            if t:
                tracker.move([actions[f - 1]], [collided[f - 1]])
            tracker.update(_est(*(getattr(est, k)[f] for k in ("in_view", "bearing", "range", "confidence", "heading"))))  # fmt: skip
            g = tracker.goal()
            for k in ("bearing", "confidence", "heading", "in_view"):
                assert getattr(got, k)[f] == pytest.approx(getattr(g, k)[0])
        start += length


@dataclass(frozen=True)
class _Settings:
    weights: tuple = (0.5, -1.0)  # a tuple reads back from JSON as a list: still the same cache


@dataclass
class _Counting:
    """A localiser that says each view's mean brightness, and counts the pairs it was shown."""

    name: str = "counting"
    camera: Camera = field(default_factory=Camera)
    config: _Settings = field(default_factory=_Settings)
    pairs: int = 0
    fail_after: int | None = None

    def estimate(self, goal_rgb, rgb):
        if self.fail_after is not None and self.pairs >= self.fail_after:
            raise KeyboardInterrupt
        n = len(rgb)
        self.pairs += n
        mean = rgb.reshape(n, -1).mean(1) / 255.0
        return _est(mean, np.zeros(n), np.ones(n), np.ones(n), np.zeros(n))


def test_the_cache_is_computed_once_resumes_after_an_interruption_and_follows_the_store(
    tiny_data_dir: Path, tmp_path, monkeypatch
):
    import shutil

    import ignav.localize.cache as cache

    monkeypatch.setattr(cache, "BLOCK", 64)
    store = tmp_path / "val.zarr"
    shutil.copytree(tiny_data_dir / "val.zarr", store)
    from ignav.data.store import TrajectoryStore

    n = TrajectoryStore.open(store).num_frames
    assert n > 128
    broken = _Counting(fail_after=128)
    with pytest.raises(KeyboardInterrupt):
        frame_estimates(store, broken, progress=False)
    key = settings_key(localizer_settings(broken))
    assert not (tmp_path / "goal_estimates" / key / "val.npy").exists()  # nothing half-written
    loc = _Counting()
    first = frame_estimates(store, loc, progress=False)
    assert loc.pairs == n - 128  # the two finished blocks were kept
    again = _Counting()
    second = frame_estimates(store, again, progress=False)
    assert again.pairs == 0  # read from the cache
    np.testing.assert_array_equal(first.in_view, second.in_view)
    assert len(first.in_view) == n
    rows = frame_camera_rows(["collided", "goal_estimate", "goal_tracked"], first, store)
    assert set(rows) == {"goal_estimate", "goal_tracked"}
    assert rows["goal_estimate"].shape == (n, 5) and rows["goal_tracked"].shape == (n, 8)
    other = _Counting(name="other")
    frame_estimates(store, other, progress=False)
    assert other.pairs == n  # another localiser's settings: another key
