"""The goal tracker: dead reckoning against the simulator's own motion, fusion, gating, forgetting."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ignav.errors import IgnavError
from ignav.localize.base import GoalEstimate
from ignav.localize.tracker import GoalTracker, TrackerConfig, replay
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


# --- temporal confirmation (eval.tracking.weak_confidence) ---

WEAK = TrackerConfig(min_confidence=0.2, weak_confidence=0.1, candidate_steps=3, reacquire=False)


def test_one_weak_fix_alone_starts_no_track():
    tracker = GoalTracker(1, WEAK)
    assert tracker.update(_fix(2.0, 0.0, conf=0.15)).tolist() == [False]
    assert not tracker.tracked[0] and np.isnan(tracker.goal().range[0])
    tracker.move([MOVE_FORWARD], [False])
    assert not tracker.tracked[0]
    low = tracker.update(_fix(1.75, 0.0, conf=0.05))  # below weak_confidence: not a weak fix
    assert low.tolist() == [False] and not tracker.tracked[0]


def test_two_agreeing_weak_fixes_start_a_track_fused_by_confidence_over_range():
    tracker = GoalTracker(1, WEAK)
    tracker.update(_fix(2.0, 0.0, conf=0.15))
    tracker.move([MOVE_FORWARD], [False])  # the candidate is now 1.75 m ahead
    assert tracker.update(_fix(1.5, 0.0, conf=0.1)).tolist() == [True]
    w1, w2 = 0.15 / 4.0, 0.1 / 1.5**2
    assert tracker.tracked[0]
    assert tracker.xy[0, 0] == pytest.approx((1.75 * w1 + 1.5 * w2) / (w1 + w2))
    assert tracker.weight[0] == pytest.approx(w1 + w2)
    assert tracker.since_fix[0] == 0 and not tracker.cand_weight[0].any()


def test_a_weak_fix_far_from_the_candidate_starts_no_track_but_waits_itself():
    tracker = GoalTracker(1, WEAK)
    tracker.update(_fix(2.0, 0.0, conf=0.15))
    tracker.move([MOVE_FORWARD], [False])
    # gate 0.75 + 0.25 * 2.0 = 1.25 m; the candidate is 1.75 m ahead, this fix 3.0 m to the left
    assert tracker.update(_fix(1.75, 3.0, conf=0.15)).tolist() == [False]
    assert not tracker.tracked[0] and (tracker.cand_weight[0] > 0).sum() == 2
    tracker.move([TURN_LEFT], [False])
    # agrees with the second candidate (now at (1.75, 3.0) turned by -30 deg), not the first
    c, s = math.cos(math.radians(-30)), math.sin(math.radians(-30))
    x, y = c * 1.75 - s * 3.0, s * 1.75 + c * 3.0
    assert tracker.update(_fix(x, y, conf=0.12)).tolist() == [True]
    np.testing.assert_allclose(tracker.xy[0], [x, y], atol=1e-12)


def test_candidates_move_with_the_agents_actions():
    tracker = GoalTracker(1, WEAK)
    tracker.update(_fix(2.0, 0.0, conf=0.15))
    tracker.move([MOVE_FORWARD], [False])  # (1.75, 0)
    tracker.move([MOVE_FORWARD], [True])  # blocked: does not move
    tracker.move([TURN_LEFT], [False])  # the goal turns 30 deg to the right
    live = tracker.cand_weight[0] > 0
    assert live.sum() == 1
    # hand-computed: (1.75 cos 30, -1.75 sin 30)
    np.testing.assert_allclose(tracker.cand_xy[0, live][0], [1.515544, -0.875], atol=1e-6)
    assert tracker.cand_age[0, live][0] == 3 and tracker.cand_moved[0, live][0]


def test_the_same_view_after_a_bump_does_not_confirm_and_candidates_expire():
    tracker = GoalTracker(1, WEAK)
    tracker.update(_fix(2.0, 0.0, conf=0.15))
    tracker.move([MOVE_FORWARD], [True])  # bumped: the same image, the same answer again
    assert tracker.update(_fix(2.0, 0.0, conf=0.15)).tolist() == [False]
    tracker = GoalTracker(1, WEAK)
    tracker.update(_fix(2.0, 0.0, conf=0.15))
    for _ in range(4):  # candidate_steps=3: gone after 4 steps
        tracker.move([TURN_LEFT], [False])
        tracker.move([TURN_RIGHT], [False])
    assert not tracker.cand_weight.any()
    assert tracker.update(_fix(2.0, 0.0, conf=0.15)).tolist() == [False]


def test_a_strong_fix_agreeing_with_a_candidate_takes_it_in():
    tracker = GoalTracker(1, WEAK)
    tracker.update(_fix(2.0, 0.0, conf=0.15))
    tracker.move([TURN_RIGHT], [False])
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    assert tracker.update(_fix(2.0 * c, 2.0 * s, conf=0.5)).tolist() == [True]
    assert tracker.weight[0] == pytest.approx(0.15 / 4 + 0.5 / 4)
    np.testing.assert_allclose(tracker.xy[0], [2.0 * c, 2.0 * s], atol=1e-12)


def test_a_weak_track_is_provisional_until_a_strong_fix_confirms_it():
    tracker = GoalTracker(2, WEAK)
    tracker.update(_fix([2.0, 2.0], [0.0, 0.0], conf=0.15))
    tracker.move([TURN_LEFT, TURN_LEFT], [False, False])
    tracker.move([TURN_RIGHT, TURN_RIGHT], [False, False])
    tracker.update(_fix([2.0, 2.0], [0.0, 0.0], conf=0.15))
    assert tracker.tracked.tolist() == [True, True]
    tracker.update(_fix([2.0, 6.0], [0.0, 0.0], conf=0.5))  # slot 1: a strong fix 4 m away
    assert tracker.xy[1, 0] == pytest.approx(6.0) and tracker.weight[1] == pytest.approx(0.5 / 36)
    assert tracker.strong.tolist() == [True, True]
    tracker.update(_fix([2.0, 2.0], [0.0, 0.0], conf=0.5))  # now gated out, as today
    assert tracker.xy[1, 0] == pytest.approx(6.0)


def test_weak_confirms_refreshes_an_existing_track_only_when_asked():
    for confirms in (False, True):
        config = TrackerConfig(
            min_confidence=0.2, weak_confidence=0.1, weak_confirms=confirms, reacquire=False
        )
        tracker = GoalTracker(1, config)
        tracker.update(_fix(2.0, 0.0, conf=0.5))
        tracker.move([STOP], [False])
        tracker.move([STOP], [False])
        took = tracker.update(_fix(2.1, 0.0, conf=0.15))
        assert took.tolist() == [confirms]
        assert tracker.since_fix[0] == (0 if confirms else 2)
        far = tracker.update(_fix(5.0, 0.0, conf=0.15))  # outside the gate: never taken
        assert far.tolist() == [False]


def test_off_is_the_tracker_of_before_on_a_recorded_walk():
    """tracker_walk.npz: six val96 episodes of a privileged_tracker run (the geometric localiser's
    answers, the actions, the bumps) and the tracked goal that `replay` gave for them before
    temporal confirmation existed (commit 7d38d42)."""
    rec = np.load(Path(__file__).with_name("tracker_walk.npz"))
    fields = GoalEstimate.__dataclass_fields__
    est = GoalEstimate(**{f: rec[f] for f in fields})
    # recorded with the gate of then (min_confidence 0.2; the default is 0.1 since the fifth round)
    was = {"min_confidence": 0.2}
    off = (
        TrackerConfig(**was),
        TrackerConfig(**was, weak_confidence=None, candidate_steps=9, weak_confirms=True),
    )
    for config in off:
        got = replay(est, rec["episode_index"], rec["action"], rec["collided"], config)
        for f in fields:
            assert np.array_equal(getattr(got, f), rec[f"tracked_{f}"], equal_nan=True), f
    for config in (
        TrackerConfig(**was, reacquire=True),
        TrackerConfig(**was, weak_confidence=0.05),
    ):
        on = replay(est, rec["episode_index"], rec["action"], rec["collided"], config)
        assert not np.array_equal(on.range, rec["tracked_range"], equal_nan=True)


def test_bad_confirmation_settings_are_refused():
    with pytest.raises(IgnavError, match=r"weak_confidence must lie in \[0, min_confidence=0.1\]"):
        TrackerConfig(weak_confidence=0.3)
    with pytest.raises(IgnavError, match="candidate_steps must be an integer >= 1"):
        TrackerConfig(weak_confidence=0.1, candidate_steps=0)


def test_the_eval_defaults_are_the_trackers_defaults():
    """Training replays the tracker with TrackerConfig(); online the agent builds it from
    eval.tracking: the two must agree when nothing is overridden."""
    from dataclasses import asdict

    from ignav.schema.eval import Tracking

    assert TrackerConfig.from_settings(asdict(Tracking())) == TrackerConfig()


# --- reacquisition (eval.tracking.reacquire) ---


def test_two_agreeing_outliers_replace_the_track_and_one_does_not():
    tracker = GoalTracker(1, TrackerConfig(reacquire=True))
    tracker.update(_fix(2.0, 0.0, conf=0.5))  # the track, 2 m ahead
    # an outlier 3 m to the left (gate 0.75 + 0.25 * 3.6): ignored, but it waits
    assert tracker.update(_fix(2.0, 3.0, conf=0.4)).tolist() == [False]
    np.testing.assert_allclose(tracker.xy[0], [2.0, 0.0])
    tracker.move([MOVE_FORWARD], [False])  # track (1.75, 0), candidate (1.75, 3)
    assert tracker.update(_fix(1.75, 2.8, conf=0.3)).tolist() == [True]
    w1, w2 = 0.4 / (4 + 9), 0.3 / (1.75**2 + 2.8**2)
    np.testing.assert_allclose(tracker.xy[0], [1.75, (3.0 * w1 + 2.8 * w2) / (w1 + w2)], atol=1e-12)
    assert tracker.weight[0] == pytest.approx(w1 + w2) and tracker.since_fix[0] == 0


def test_an_outlier_again_after_a_bump_or_off_does_not_replace_the_track():
    for config, action, collided in (
        (TrackerConfig(reacquire=True), MOVE_FORWARD, True),  # the same image: not another view
        (TrackerConfig(reacquire=False), TURN_LEFT, False),
    ):
        tracker = GoalTracker(1, config)
        tracker.update(_fix(2.0, 0.0, conf=0.5))
        tracker.update(_fix(2.0, 3.0, conf=0.4))
        tracker.move([action], [collided])
        before = tracker.xy[0].copy()
        c, s = math.cos(math.radians(-30)), math.sin(math.radians(-30))
        again = (2.0, 3.0) if collided else (c * 2.0 - s * 3.0, s * 2.0 + c * 3.0)
        assert tracker.update(_fix(*again, conf=0.4)).tolist() == [False]
        np.testing.assert_allclose(tracker.xy[0], before)
