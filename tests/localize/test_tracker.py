"""The goal tracker: dead reckoning against the simulator's own motion, fusion, gating, forgetting."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ignav.errors import IgnavError
from ignav.localize.base import GoalEstimate
from ignav.localize.tracker import GoalTracker, TrackerConfig
from ignav.sim.agent import AgentState, step_agent
from ignav.sim.env import load_scene
from ignav.sim.visibility import bearing
from ignav.task import MOVE_FORWARD, STOP, TURN_LEFT, TURN_RIGHT


def _fix(x, y, conf=1.0):
    x, y = np.atleast_1d(x).astype(float), np.atleast_1d(y).astype(float)
    return GoalEstimate(
        in_view=np.ones(len(x)), bearing=np.arctan2(y, x), range=np.hypot(x, y),
        confidence=np.full(len(x), conf), heading=np.zeros(len(x)),
    )  # fmt: skip


def test_dead_reckoning_follows_the_simulator_through_moves_turns_and_collisions():
    _, nav = load_scene("gridhouse/100000")
    rng = np.random.default_rng(0)
    x, y = nav.standable_points()[rng.integers(1000)]
    state = AgentState(float(x), float(y), 0)
    goal = (x + 2.0, y + 1.0)
    tracker = GoalTracker(1)

    def truth(s):
        b = bearing(s.x, s.y, s.heading, *goal)
        r = math.hypot(goal[0] - s.x, goal[1] - s.y)
        return np.array([r * math.cos(b), r * math.sin(b)])

    tracker.update(_fix(*truth(state)))
    collisions = 0
    for _ in range(300):
        action = int(rng.choice([MOVE_FORWARD, MOVE_FORWARD, TURN_LEFT, TURN_RIGHT, STOP]))
        state, collided = step_agent(nav, state, action)
        collisions += collided
        tracker.move([action], [collided])
        tracker.since_fix[:] = 0  # keep the track alive: this test is about the motion only
        np.testing.assert_allclose(tracker.xy[0], truth(state), atol=1e-9)
    assert collisions > 0


def test_fixes_are_fused_by_confidence_over_range_and_outliers_are_gated():
    tracker = GoalTracker(2)
    tracker.update(_fix([2.0, 2.0], [0.0, 0.0]))
    took = tracker.update(_fix([2.2, 6.0], [0.0, 0.0], conf=1.0))  # slot 1: 4 m away, an outlier
    assert took.tolist() == [True, False]
    # weights conf / range^2: (2 * 1/4 + 2.2 * 1/4.84) / (1/4 + 1/4.84)
    assert tracker.xy[0, 0] == pytest.approx((2 / 4 + 2.2 / 4.84) / (1 / 4 + 1 / 4.84))
    assert tracker.xy[1, 0] == pytest.approx(2.0)
    low = tracker.update(_fix([5.0, 5.0], [0.0, 0.0], conf=0.1))  # below min_confidence
    assert not low.any()


def test_a_track_is_forgotten_without_fixes_and_the_stop_rule_needs_a_recent_fix():
    tracker = GoalTracker(1, TrackerConfig(forget_steps=3))
    tracker.update(_fix(0.5, 0.0))
    assert tracker.stop(radius=1.0, confirmed_within=1).tolist() == [True]
    tracker.move([STOP], [False])
    tracker.move([STOP], [False])
    assert tracker.stop(radius=1.0, confirmed_within=1).tolist() == [False]  # too old a fix
    assert tracker.goal().confidence[0] == pytest.approx(0.5)
    tracker.move([STOP], [False])
    tracker.move([STOP], [False])
    assert not tracker.tracked[0] and np.isnan(tracker.goal().range[0])
    assert tracker.goal().in_view[0] == 0.0


def test_a_goal_behind_is_tracked_but_not_in_view():
    tracker = GoalTracker(1)
    tracker.update(_fix(-1.0, 0.1))
    g = tracker.goal()
    assert tracker.tracked[0] and g.in_view[0] == 0.0
    assert abs(g.bearing[0]) > math.radians(170)


def test_bad_settings_are_refused():
    with pytest.raises(IgnavError, match="forget_steps must be an integer >= 1"):
        TrackerConfig(forget_steps=0)
    with pytest.raises(IgnavError, match=r"min_confidence must lie in \[0, 1\]"):
        TrackerConfig(min_confidence=2.0)
