"""The inference API: Policy protocol, FIFO context, top-k sampling rule, PolicyInference."""

from __future__ import annotations

import pytest
import torch

from ignav.errors import IgnavError
from ignav.models.gru import BCGRU
from ignav.models.inference import (
    ArgmaxStop,
    ContextBuffer,
    Policy,
    PolicyInference,
    TopKSampling,
    action_rule,
)
from ignav.models.policy import GCBCTransformer
from ignav.task import BOS, NUM_ACTIONS

D = 6


def _transformer(T=4):
    torch.manual_seed(0)
    return GCBCTransformer(
        D, d_model=16, n_layers=1, n_heads=2, d_ff=32, dropout=0.0, context_length=T
    )


def _gru(T=4):
    torch.manual_seed(0)
    return BCGRU(D, d_model=16, n_layers=1, dropout=0.0, context_length=T)


@pytest.mark.parametrize("make", [_transformer, _gru])
def test_both_policies_satisfy_the_protocol_and_act_reads_each_rows_last_step(make):
    policy = make().eval()
    assert isinstance(policy, Policy)
    assert policy.context_length == 4 and policy.num_parameters() > 0
    g = torch.Generator().manual_seed(0)
    goal, obs = torch.randn(3, D, generator=g), torch.randn(3, 4, D, generator=g)
    prev = torch.randint(0, NUM_ACTIONS, (3, 4), generator=g)
    prev[:, 0] = BOS
    logits = policy(goal, obs, prev)
    lengths = torch.tensor([4, 1, 2])
    out = policy.act(goal, obs, prev, lengths)
    torch.testing.assert_close(out, logits[torch.arange(3), lengths - 1])
    # Causal: a row's result is the same as decoding its unpadded context alone.
    for i, n in enumerate(lengths.tolist()):
        alone = policy.act(goal[i : i + 1], obs[i : i + 1, :n], prev[i : i + 1, :n])
        torch.testing.assert_close(out[i : i + 1], alone, rtol=1e-5, atol=1e-6)


def test_fifo_holds_last_t_steps_in_order():
    T, dim = 4, 3
    buf = ContextBuffer(num_slots=2, context_length=T, dim=dim)
    buf.reset([0, 1])
    for t in range(T + 3):
        # Slot 0 sees observation t (features all = t) and then takes action t % 4.
        buf.push([0], torch.full((1, dim), float(t)))
        buf.record_action([0], [t % 4])
    obs, prev, lengths = buf.context([0])
    assert lengths.tolist() == [T]
    assert obs[0, :, 0].tolist() == [3.0, 4.0, 5.0, 6.0]  # the last T observations, oldest first
    # prev[i] is the action taken before obs[i]: action t-1 for observation t.
    assert prev[0].tolist() == [2 % 4, 3 % 4, 4 % 4, 5 % 4]
    # A reset slot starts over from BOS.
    buf.reset([0])
    buf.push([0], torch.zeros(1, dim))
    obs, prev, lengths = buf.context([0])
    assert lengths.tolist() == [1] and prev[0].tolist() == [BOS]


def test_fifo_right_pads_mixed_lengths_and_grows():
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
    buf.ensure(4)  # new slots start empty; the old ones keep their contexts
    buf.reset([3])
    buf.push([3], torch.tensor([[7.0]]))
    obs, prev, lengths = buf.context([0, 3])
    assert lengths.tolist() == [2, 1] and obs[1, 0, 0] == 7.0 and prev[1, 0] == BOS


def test_topk_k1_is_argmax_and_k2_avoids_two_least_likely():
    logits = torch.randn(64, 4, generator=torch.Generator().manual_seed(0))
    gens = [torch.Generator().manual_seed(i) for i in range(64)]
    assert TopKSampling(k=1)(logits, gens) == logits.argmax(-1).tolist()
    worst2 = logits.argsort(-1)[:, :2]
    top2 = TopKSampling(k=2)
    for rep in range(20):
        actions = torch.tensor(top2(logits, gens))
        assert not (worst2 == actions[:, None]).any(), rep
    # k=2 does sample both of the two most likely actions somewhere (not greedy in disguise).
    hot = TopKSampling(k=2, temperature=5.0)
    draws = {hot(logits[:1], gens[:1])[0] for _ in range(50)}
    assert len(draws) == 2


def test_topk_temperature_concentrates_on_argmax():
    logits = torch.tensor([[0.0, 5.0, 4.9, -3.0], [9.0, 0.0, 0.0, 8.0]])
    gen = torch.Generator().manual_seed(0)
    draws = torch.stack([TopKSampling(2).sample(logits, gen) for _ in range(300)])
    assert set(draws[:, 0].tolist()) == {1, 2}  # only the top 2 are ever drawn
    assert set(draws[:, 1].tolist()) == {0, 3}
    cold = torch.stack([TopKSampling(2, 0.01).sample(logits, gen) for _ in range(50)])
    assert (cold[:, 0] == 1).all()


@pytest.mark.parametrize(
    ("k", "temperature", "match"),
    [
        (0, 1.0, r"sampling\.k"),
        (5, 1.0, r"sampling\.k"),
        (1.5, 1.0, r"sampling\.k"),
        (True, 1.0, r"sampling\.k"),
        (2, 0.0, r"sampling\.temperature"),
        (2, -1.0, r"sampling\.temperature"),
        (2, float("nan"), r"sampling\.temperature"),
    ],
)
def test_sampling_settings_are_validated_when_built(k, temperature, match):
    with pytest.raises(IgnavError, match=match):
        TopKSampling(k, temperature)


# STOP (id 0) is the 2nd-best action of row 0 and the best of row 1; row 2 makes every action likely.
STOP_SECOND = torch.tensor([[1.0, 2.0, 0.0, -1.0], [3.0, 1.0, 2.5, 0.0], [0.1, 0.0, 0.0, 0.0]])


def test_stop_rule_sample_draws_a_second_best_stop_and_argmax_never_does():
    sample, argmax = action_rule(2, 1.0, "sample"), action_rule(2, 1.0, "argmax")
    gens = [torch.Generator().manual_seed(i) for i in range(3)]
    drawn = [sample(STOP_SECOND[:1], gens[:1])[0] for _ in range(200)]
    assert set(drawn) == {0, 1}  # the paper's rule: STOP is one more top-k token
    for _ in range(200):
        row0, row1, row2 = argmax(STOP_SECOND, gens)
        assert row0 in (1, 2)  # STOP masked out: the top 2 among the moves (forward, left)
        assert row1 == 0  # STOP as the arg-max is chosen
        assert row2 == 0
    moves = {argmax(STOP_SECOND[:1], gens[:1])[0] for _ in range(200)}
    assert moves == {1, 2}
    # k=4 among the moves caps at the three moves; STOP stays out.
    wide = action_rule(4, 1.0, "argmax")
    assert {wide(STOP_SECOND[:1], gens[:1])[0] for _ in range(300)} == {1, 2, 3}


def test_stop_rule_sample_is_plain_topk_with_the_same_draws():
    rule = action_rule(2, 1.0, "sample")
    assert isinstance(rule, TopKSampling) and (rule.k, rule.temperature) == (2, 1.0)
    logits = torch.randn(32, 4, generator=torch.Generator().manual_seed(1))
    a = rule(logits, [torch.Generator().manual_seed(i) for i in range(32)])
    b = TopKSampling(2, 1.0)(logits, [torch.Generator().manual_seed(i) for i in range(32)])
    assert a == b
    assert isinstance(action_rule(1, 1.0, "argmax"), ArgmaxStop)


def test_stop_rule_prob_stops_from_its_threshold_and_never_draws_stop_below_it():
    # STOP probabilities (softmax over all four actions): row 0 = 1/4 (all equal); row 1 =
    # e^1 / (e^1 + 3) = 0.475; row 2 = e^-3 / (e^-3 + e^2 + 2) = 0.0053 (STOP far the least likely).
    logits = torch.tensor([[0.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [-3.0, 2.0, 0.0, 0.0]])
    gens = [torch.Generator().manual_seed(i) for i in range(3)]
    at_025 = action_rule(2, 1.0, "prob", stop_prob=0.25)
    at_03 = action_rule(2, 1.0, "prob", stop_prob=0.3)
    at_05 = action_rule(2, 1.0, "prob", stop_prob=0.5)
    for _ in range(100):
        assert at_025(logits, gens)[:2] == [0, 0]  # 1/4 reaches 0.25 (>=), 0.475 too
        a0, a1, _ = at_03(logits, gens)
        assert a0 != 0 and a1 == 0
        assert 0 not in at_05(logits, gens)  # 0.475 < 0.5: the moves only, below the threshold
    # Below the threshold STOP is masked out even where the paper's top-2 rule would draw it.
    second = torch.tensor([[1.0, 1.2, -1.0, -1.0]])  # STOP second best, p(STOP) = 0.40
    assert {at_05(second, gens[:1])[0] for _ in range(200)} == {1, 2}
    # The STOP step draws nothing: the generator is where it was.
    g = torch.Generator().manual_seed(7)
    state = g.get_state()
    assert at_025(logits[1:2], [g]) == [0] and torch.equal(g.get_state(), state)


@pytest.mark.parametrize("p", [0.0, 1.0, -0.1, float("nan"), True])
def test_stop_rule_prob_threshold_is_validated(p):
    with pytest.raises(
        IgnavError, match=r"eval\.stop_prob must be a probability strictly between 0 and 1"
    ):
        action_rule(2, 1.0, "prob", stop_prob=p)


def test_unknown_stop_rule_names_the_choices():
    with pytest.raises(
        IgnavError,
        match=r"eval\.stop must be one of sample, argmax, prob, head, oracle, oracle_view, oracle_seen, detector, "
        r"tracking, got 'never'",
    ):
        action_rule(2, 1.0, "never")
    with pytest.raises(IgnavError, match=r"sampling\.k"):
        action_rule(0, 1.0, "argmax")


def test_inference_is_independent_of_the_other_slots():
    """An episode's actions depend on its own seed and observations, not on the batch beside it."""
    g = torch.Generator().manual_seed(3)
    goals, obs = torch.randn(3, D, generator=g), torch.randn(9, 3, D, generator=g)
    seeds = [11, 12, 13]

    def run(slot_groups):
        inf = PolicyInference(_transformer().eval(), TopKSampling(2, 1.0))
        out = {}
        for group in slot_groups:
            inf.reset(group, goals[group], [seeds[s] for s in group])
        for t in range(9):  # 9 steps with T=4: the FIFO drops old steps
            for group in slot_groups:
                for s, a in zip(group, inf.select_action(group, obs[t, group])):
                    out.setdefault(s, []).append(a)
        return out

    together = run([[0, 1, 2]])
    assert run([[0], [1], [2]]) == together
    assert run([[2, 0], [1]]) == together
    assert len(set(map(tuple, together.values()))) > 1  # the seeds do make episodes differ


def test_inference_records_actions_and_accepts_an_override():
    inf = PolicyInference(_transformer(), TopKSampling(1))
    inf.reset([0, 1], torch.zeros(2, D), [0, 1])
    first = inf.select_action([0, 1], torch.ones(2, D))
    assert inf.last_logits.shape == (2, NUM_ACTIONS)
    assert inf.buffer.last_action.tolist() == first
    inf.record_actions([1], [3])  # e.g. an expert took over in slot 1
    inf.select_action([0, 1], torch.ones(2, D))
    _, prev, lengths = inf.buffer.context([0, 1])
    assert lengths.tolist() == [2, 2]
    assert prev[:, 0].tolist() == [BOS, BOS] and prev[:, 1].tolist() == [first[0], 3]
    # Starting an episode in a slot beyond the first batch grows the buffer.
    inf.reset([3], torch.zeros(1, D), [5])
    assert len(inf.select_action([3], torch.ones(1, D))) == 1


def test_inference_leaves_the_policy_mode_as_it_was():
    policy = _transformer().train()
    inf = PolicyInference(policy)
    inf.reset([0], torch.zeros(1, D), [0])
    inf.select_action([0], torch.ones(1, D))
    assert policy.training


def test_inference_context_length_checks():
    assert PolicyInference(_transformer(T=4)).T == 4
    assert PolicyInference(_transformer(T=4), context_length=2).T == 2
    with pytest.raises(IgnavError, match="positions"):
        PolicyInference(_transformer(T=4), context_length=5)
    with pytest.raises(IgnavError, match="reset"):
        PolicyInference(_transformer()).select_action([0], torch.ones(1, D))
