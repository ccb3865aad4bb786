"""Rollout machinery with fakes: FIFO buffer, top-k sampling, batch-size independence, bad input."""

from __future__ import annotations

import pytest
import torch
from conftest import FakeEnv, TinyModule

from ignav.errors import IgnavError
from ignav.eval.rollout import (
    BOS,
    ContextBuffer,
    LearnedAgent,
    RandomAgent,
    episode_seed,
    rollout,
    sample_per_episode,
)


def test_fifo_holds_last_t_steps_in_order():
    T, D = 4, 3
    buf = ContextBuffer(num_slots=2, context_length=T, dim=D)
    buf.reset([0, 1])
    steps = T + 3
    for t in range(steps):
        # Slot 0 sees observation t (features all = t) and then takes action t % 4.
        buf.push([0], torch.full((1, D), float(t)))
        buf.record_action([0], [t % 4])
    obs, prev, lengths = buf.context([0])
    assert lengths.tolist() == [T]
    assert obs[0, :, 0].tolist() == [3.0, 4.0, 5.0, 6.0]  # the last T observations, oldest first
    # prev[i] is the action taken before obs[i]: action t-1 for observation t.
    assert prev[0].tolist() == [2 % 4, 3 % 4, 4 % 4, 5 % 4]
    # The untouched slot still starts from BOS, and a reset slot starts over.
    buf.reset([0])
    buf.push([0], torch.zeros(1, D))
    obs, prev, lengths = buf.context([0])
    assert lengths.tolist() == [1] and prev[0].tolist() == [BOS]


def test_fifo_right_pads_mixed_lengths():
    buf = ContextBuffer(num_slots=2, context_length=4, dim=1)
    buf.reset([0, 1])
    buf.push([0, 1], torch.tensor([[1.0], [10.0]]))
    buf.record_action([0, 1], [1, 2])
    buf.push([0], torch.tensor([[2.0]]))
    obs, prev, lengths = buf.context([0, 1])
    assert lengths.tolist() == [2, 1]
    assert obs.shape == (2, 2, 1)
    assert obs[0, :, 0].tolist() == [1.0, 2.0] and prev[0].tolist() == [BOS, 1]
    assert obs[1, 0, 0] == 10.0 and prev[1, 0] == BOS


def test_topk_k1_is_argmax_and_k2_avoids_two_least_likely():
    gen = torch.Generator().manual_seed(0)
    logits = torch.randn(64, 4, generator=gen)
    gens = [torch.Generator().manual_seed(i) for i in range(64)]
    assert sample_per_episode(logits, 1, 1.0, gens) == logits.argmax(-1).tolist()
    worst2 = logits.argsort(-1)[:, :2]
    for rep in range(20):
        actions = torch.tensor(sample_per_episode(logits, 2, 1.0, gens))
        assert not (worst2 == actions[:, None]).any(), rep
    # k=2 does sample both of the two most likely actions somewhere (not greedy in disguise).
    draws = torch.tensor([sample_per_episode(logits[:1], 2, 5.0, gens[:1])[0] for _ in range(50)])
    assert len(set(draws.tolist())) == 2


def test_episode_seed_is_stable_and_distinct():
    assert episode_seed(0, "ep1") == episode_seed(0, "ep1")
    assert episode_seed(0, "ep1") != episode_seed(1, "ep1")
    assert episode_seed(0, "ep1") != episode_seed(0, "ep2")
    assert episode_seed(0, "a") == 7462446685336499101  # never Python's salted hash


def _summary(results):
    return [(r.episode_id, r.actions, r.success, r.spl, r.failure) for r in results]


@pytest.mark.parametrize("agent_kind", ["random", "learned"])
def test_results_independent_of_batch_size(fake_episodes, agent_kind):
    def make_env():
        return FakeEnv(step_limits={"easy": 40, "medium": 60})  # untrained policies rarely STOP

    def run(bs):
        agent = RandomAgent() if agent_kind == "random" else LearnedAgent(TinyModule(), k=2)
        return rollout(agent, fake_episodes, make_env, batch_size=bs, seed=7)

    base = run(1)
    assert [r.episode_id for r in base] == [e.episode_id for e in fake_episodes]
    for bs in (3, 8):
        assert _summary(run(bs)) == _summary(base)
    # A different seed changes the random agent's actions.
    if agent_kind == "random":
        other = rollout(RandomAgent(), fake_episodes, make_env, batch_size=4, seed=8)
        assert _summary(other) != _summary(base)


def test_step_limit_and_metrics_of_a_rollout(fake_episodes):
    class Spinner:
        name = "spin"

        def reset(self, *a):
            pass

        def act(self, slots, obs, envs):
            return [2] * len(slots)  # always turn left: never moves, never stops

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
        LearnedAgent(TinyModule(context_length=4), context_length=9)
    with pytest.raises(IgnavError, match=r"sampling\.k"):
        LearnedAgent(TinyModule(), k=5)
