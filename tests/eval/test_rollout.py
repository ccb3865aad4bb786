"""Rollout machinery with fakes: per-episode seeds, batch-size independence, env measures, bad input.

The FIFO context and the sampling rule are tested with the inference API (tests/models/test_inference.py).
"""

from __future__ import annotations

import dataclasses

import pytest
import torch
from eval_fixtures import FakeEnv, TinyModule

from ignav.agent import Agent
from ignav.errors import IgnavError
from ignav.eval.rollout import RandomAgent, episode_seed, rollout


def test_episode_seed_is_stable_and_distinct():
    assert episode_seed(0, "ep1") == episode_seed(0, "ep1")
    assert episode_seed(0, "ep1") != episode_seed(1, "ep1")
    assert episode_seed(0, "ep1") != episode_seed(0, "ep2")
    assert episode_seed(0, "a") == 7462446685336499101  # never Python's salted hash


def _summary(results):
    return [(r.episode_id, r.actions, r.success, r.spl, r.failure) for r in results]


def _head_agent():
    """The `head` stop rule: its per-slot counts must follow episodes, not slots or batches."""
    from ignav.models.policy import GCBCTransformer

    torch.manual_seed(0)
    policy = GCBCTransformer(
        6, d_model=16, n_layers=1, n_heads=2, d_ff=32, dropout=0.0, context_length=4,
        distance_head=True,
    )  # fmt: skip
    with torch.no_grad():  # an untrained head reads ~0 m; shift it to ~1.2 m so tau matters
        policy.distance.net[-1].bias.fill_(0.8)
        policy.distance.net[-1].weight.mul_(100.0)  # and make it vary from step to step
    module = TinyModule(policy=policy)
    return Agent.from_config(
        {"sampling": {"k": 2}, "stop": "head", "stop_head": {"tau": 1.0, "n": 3}}, module
    )


@pytest.mark.parametrize("agent_kind", ["random", "learned", "learned_head"])
def test_results_independent_of_batch_size(fake_episodes, agent_kind):
    def make_env():
        return FakeEnv(step_limits={"easy": 40, "medium": 60})  # untrained policies rarely STOP

    def run(bs):
        if agent_kind == "random":
            agent = RandomAgent()
        elif agent_kind == "learned":
            agent = Agent.from_config({"sampling": {"k": 2}}, TinyModule())
        else:
            agent = _head_agent()
        return rollout(agent, fake_episodes, make_env, batch_size=bs, seed=7)

    base = run(1)
    assert [r.episode_id for r in base] == [e.episode_id for e in fake_episodes]
    if (
        agent_kind == "learned_head"
    ):  # some stop by the head (3 reads < tau in a row), some time out
        stops = [r.called_stop for r in base]
        assert any(stops) and not all(stops)
        assert all(len(r.actions) >= 3 for r in base)
    for bs in (3, 8):
        assert _summary(run(bs)) == _summary(base)
    # A different seed changes the random agent's actions.
    if agent_kind == "random":
        other = rollout(RandomAgent(), fake_episodes, make_env, batch_size=4, seed=8)
        assert _summary(other) != _summary(base)


def test_random_no_stop_never_stops_and_fails_by_timeout(fake_episodes):
    eps = [e for e in fake_episodes if e.difficulty == "easy"][:4]
    res = rollout(RandomAgent(stop=False), eps, FakeEnv, batch_size=2, seed=3)
    for r in res:
        assert 0 not in r.actions and set(r.actions) == {1, 2, 3}  # all three moves, uniformly
        assert r.truncated and not r.called_stop and r.success == 0.0 and r.spl == 0.0
        assert r.episode_length == 100 and r.path_length > 0  # it walks; SoftSPL can be > 0
    counts = [sum(a == m for r in res for a in r.actions) for m in (1, 2, 3)]
    assert min(counts) > 0.25 * sum(counts)  # about a third each
    assert RandomAgent(stop=False).name == "random_no_stop" and RandomAgent().name == "random"
    # The paper's random agent (STOP included) stops within a few steps on these episodes.
    assert all(r.called_stop for r in rollout(RandomAgent(), eps, FakeEnv, 2, seed=3))


def test_step_limit_and_metrics_of_a_rollout(fake_episodes):
    class Spinner:
        name = "spin"

        def reset(self, batch):
            pass

        def select_action(self, batch):
            return [2] * len(batch["slot"])  # always turn left: never moves, never stops

    res = rollout(Spinner(), fake_episodes[:4], FakeEnv, batch_size=2)
    for r, ep in zip(res, fake_episodes[:4]):
        assert r.episode_length == {"easy": 100, "medium": 350}[ep.difficulty]
        assert r.truncated and not r.called_stop and r.success == 0.0 and r.spl == 0.0
        assert r.failure == "timeout" and r.path_length == 0.0


def test_recording_keeps_frames_only_for_named_episodes(fake_episodes):
    res = rollout(RandomAgent(), fake_episodes[:3], FakeEnv, batch_size=3, record={"ep001"})
    assert res[0].frames is None and res[2].frames is None
    assert len(res[1].frames) == res[1].episode_length + 1


def test_context_longer_than_model_positions_is_an_error():
    with pytest.raises(IgnavError, match="positions"):
        Agent.from_config({"online": {"context_length": 9}}, TinyModule(context_length=4))
    with pytest.raises(IgnavError, match=r"sampling\.k"):
        Agent.from_config({"sampling": {"k": 5}}, TinyModule())
    with pytest.raises(IgnavError, match=r"sampling\.temperature"):
        Agent.from_config({"sampling": {"temperature": 0}}, TinyModule())


def test_results_report_the_envs_measures(fake_episodes):
    """Success/SPL/SoftSPL come from the env's last info, so a start at the goal is counted once."""
    at_goal = dataclasses.replace(
        fake_episodes[0], goal_position=(0.5, 0.0), geodesic_distance=0.0, euclidean_distance=0.0
    )

    class StopAtOnce:
        name = "stop"

        def reset(self, batch):
            pass

        def select_action(self, batch):
            return [0] * len(batch["slot"])

    res = rollout(StopAtOnce(), [at_goal, fake_episodes[4]], FakeEnv, batch_size=2)
    # l = p = 0: the walked path equals the shortest one, efficiency 1 (ignav.sim.metrics).
    assert (res[0].success, res[0].spl, res[0].soft_spl) == (1.0, 1.0, 1.0)
    # STOP at the start 3.5 m from the goal: no success; SoftSPL 0 (no progress).
    assert (res[1].success, res[1].spl, res[1].soft_spl) == (0.0, 0.0, 0.0)
    assert res[1].failure == "premature_stop_2_5m" and res[1].called_stop


def test_walking_through_the_goal_is_a_missed_stop_and_wall_collisions_are_counted(fake_episodes):
    """Straight ahead from x=0.5 through the goal at x=2.5 into the room's end wall at x=4."""

    class Walker:
        name = "walk"

        def reset(self, batch):
            pass

        def select_action(self, batch):
            return [1] * len(batch["slot"])

    ep = fake_episodes[1]
    assert (ep.goal_position, ep.start_heading, ep.difficulty) == ((2.5, 0.0), 0.0, "easy")
    (r,) = rollout(Walker(), [ep], FakeEnv)
    assert r.min_distance_to_goal == 0.0  # at the goal after 8 steps
    assert r.distance_to_goal == 1.5 and r.truncated and r.episode_length == 100
    # 14 steps reach x=4; the other 86 bump into the end wall (FakeEnv's walls are all walls).
    assert (r.collisions, r.wall_collisions, r.furniture_collisions) == (86, 86, 0)
    assert r.failure == "missed_stop"
    assert r.to_json()["min_distance_to_goal"] == 0.0
    assert r.blank_goal  # FakeEnv's goal images are one flat colour
