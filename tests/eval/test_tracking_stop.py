"""eval.stop=tracking: a camera-only stop on a goal tracker fed by a localiser's fixes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from eval_fixtures import gridhouse_envs, sample_few_episodes, save_tiny_checkpoint

from ignav.agent import Agent
from ignav.agent.agent import Tracking
from ignav.errors import IgnavError
from ignav.eval.checkpoints import load_learned_module
from ignav.eval.rollout import rollout
from ignav.localize.base import GoalEstimate
from ignav.localize.tracker import GoalTracker, TrackerConfig
from ignav.task import MOVE_FORWARD, TURN_LEFT


@pytest.fixture(scope="module")
def module(tmp_path_factory):
    path = tmp_path_factory.mktemp("tracking") / "run/checkpoints/last.ckpt"
    return load_learned_module(save_tiny_checkpoint(path))


class _AheadLocalizer:
    """Says the goal stands `d` m straight ahead, fully confident, in the first views only."""

    def __init__(self, d: float, fixes: int):
        self.d, self.fixes, self.calls = d, fixes, 0

    def estimate(self, goal_rgb, rgb) -> GoalEstimate:
        n = len(rgb)
        self.calls += 1
        conf = 1.0 if self.calls <= self.fixes else 0.0
        return GoalEstimate(
            np.ones(n), np.zeros(n), np.full(n, self.d), np.full(n, conf), np.zeros(n)
        )


def _says(t, views, slots):
    t.observe(views, slots)  # the localiser's fix of the new views, once the track has moved
    return t.says(slots)


def test_the_tracker_carries_a_fix_through_the_moves_and_a_bump_does_not_move_it():
    t = Tracking(_AheadLocalizer(1.5, fixes=1), GoalTracker(0, TrackerConfig()), 0.75, 8)
    views = [np.full((4, 4, 3), v, np.uint8) for v in range(5)]
    t.reset([0], [views[0]])
    assert _says(t, [views[0]], [0]) == [False]  # 1.5 m ahead: not yet
    t.took([0], [MOVE_FORWARD], [views[0]])
    assert _says(t, [views[1]], [0]) == [False]  # 1.25 m
    t.took([0], [MOVE_FORWARD], [views[1]])
    assert _says(t, [views[1]], [0]) == [False]  # the view did not change: a bump, still 1.25 m
    assert t.tracker.xy[0, 0] == pytest.approx(1.25)
    t.took([0], [MOVE_FORWARD], [views[1]])
    assert _says(t, [views[2]], [0]) == [False]  # 1.0 m
    t.took([0], [MOVE_FORWARD], [views[2]])
    assert _says(t, [views[3]], [0]) == [True]  # 0.75 m, fix 4 steps ago: STOP
    t.took([0], [TURN_LEFT], [views[3]])
    _says(t, [views[4]], [0])
    x, y = t.tracker.xy[0]
    assert math.degrees(math.atan2(y, x)) == pytest.approx(-30.0)  # turned left: goal to the right


def test_a_stale_track_does_not_stop():
    t = Tracking(_AheadLocalizer(0.5, fixes=1), GoalTracker(0, TrackerConfig()), 0.75, 1)
    views = [np.full((4, 4, 3), v, np.uint8) for v in range(4)]
    t.reset([3], [views[0]])
    assert _says(t, [views[0]], [3]) == [True]
    for k in (1, 2):
        t.took([3], [TURN_LEFT], [views[k - 1]])
        said = _says(t, [views[k]], [3])
    assert said == [False]  # within reach, but no fix for 2 steps > confirmed_within=1


def test_eval_stop_tracking_rolls_out_with_the_geometric_localiser(module):
    agent = Agent.from_config({"stop": "tracking"}, module, name="tracking")
    assert agent.sensors == {}  # camera only: no privileged key
    episodes = sample_few_episodes()[:2]
    results = rollout(agent, episodes, gridhouse_envs(30), batch_size=2, seed=0)
    assert len(results) == 2 and all(r.episode_length >= 1 for r in results)
    assert agent.timings["localize"] > 0


def test_eval_stop_tracking_without_a_localiser_is_one_line(module):
    with pytest.raises(IgnavError, match=r"eval.stop=tracking needs a goal localiser"):
        Agent.from_config({"stop": "tracking", "tracking": {"localizer": None}}, module)
    with pytest.raises(IgnavError, match="unknown localizer 'geometrc'"):
        Agent.from_config({"stop": "tracking", "tracking": {"localizer": "geometrc"}}, module)


def test_eval_tracking_confirmation_settings_reach_the_agents_tracker(module):
    agent = Agent.from_config(
        {
            "stop": "tracking",
            "tracking": {"weak_confidence": 0.1, "candidate_steps": 3, "weak_confirms": True},
        },
        module,
    )
    config = agent.tracking.tracker.config
    assert (config.weak_confidence, config.candidate_steps, config.weak_confirms) == (0.1, 3, True)
    assert (
        Agent.from_config({"stop": "tracking"}, module).tracking.tracker.config == TrackerConfig()
    )
    with pytest.raises(IgnavError, match=r"weak_confidence must lie in \[0, min_confidence=0.1\]"):
        Agent.from_config({"stop": "tracking", "tracking": {"weak_confidence": 0.3}}, module)
