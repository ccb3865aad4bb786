"""The goal-distance head on both policies and the `head` stop rule (counter, reset, masked STOP)."""

from __future__ import annotations

import pytest
import torch

from ignav.errors import IgnavError
from ignav.models.gru import BCGRU
from ignav.models.inference import HeadStop, PolicyInference, TopKSampling, action_rule
from ignav.models.policy import GCBCTransformer, distance_from_log, distance_target
from ignav.task import BOS, NUM_ACTIONS, STOP

D = 6


def _transformer(head=True, T=4):
    torch.manual_seed(0)
    return GCBCTransformer(
        D, d_model=16, n_layers=1, n_heads=2, d_ff=32, dropout=0.0, context_length=T,
        distance_head=head,
    )  # fmt: skip


def _gru(head=True, T=4):
    torch.manual_seed(0)
    return BCGRU(D, d_model=16, n_layers=1, dropout=0.0, context_length=T, distance_head=head)


def _inputs(B=3, t=4):
    g = torch.Generator().manual_seed(0)
    prev = torch.randint(0, NUM_ACTIONS, (B, t), generator=g)
    prev[:, 0] = BOS
    return torch.randn(B, D, generator=g), torch.randn(B, t, D, generator=g), prev


@pytest.mark.parametrize("make", [_transformer, _gru])
def test_head_is_off_by_default_and_forward_is_unchanged_by_it(make):
    plain, with_head = make(head=False), make(head=True)
    assert not plain.has_distance_head and with_head.has_distance_head
    assert not any(k.startswith("distance.") for k in plain.state_dict())
    # The default constructor is the paper's model: no head parameters at all.
    default = GCBCTransformer(D, d_model=16, n_layers=1, n_heads=2, d_ff=32, context_length=4)
    assert not default.has_distance_head
    goal, obs, prev = _inputs()
    logits, log_d = with_head.eval().heads(goal, obs, prev)
    assert logits.shape == (3, 4, NUM_ACTIONS) and log_d.shape == (3, 4)
    torch.testing.assert_close(logits, with_head(goal, obs, prev))
    logits0, none = plain.eval().heads(goal, obs, prev)
    assert none is None
    torch.testing.assert_close(logits0, plain(goal, obs, prev))


@pytest.mark.parametrize("make", [_transformer, _gru])
def test_head_trains_its_loss_falls(make):
    policy = make().train()
    goal, obs, prev = _inputs(B=8)
    true = torch.rand(8, 4) * 6  # metres
    opt = torch.optim.Adam(policy.parameters(), lr=3e-3)
    losses = []
    for _ in range(60):
        _, log_d = policy.heads(goal, obs, prev)
        loss = torch.nn.functional.smooth_l1_loss(log_d, distance_target(true))
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    assert losses[-1] < 0.3 * losses[0]


def test_distance_target_round_trips_and_clamps():
    d = torch.tensor([0.0, 0.5, 1.0, 7.5])
    torch.testing.assert_close(distance_from_log(distance_target(d)), d)
    assert float(distance_from_log(torch.tensor(-3.0))) == 0.0


def _logits(n, stop_best=True):
    row = torch.tensor([5.0, 1.0, 0.5, 0.2]) if stop_best else torch.tensor([-5.0, 1.0, 0.5, 0.2])
    return row.repeat(n, 1)


def _gens(n, seed=0):
    return [torch.Generator().manual_seed(seed + i) for i in range(n)]


def test_head_rule_stops_after_n_consecutive_steps_below_tau_and_masks_stop_otherwise():
    rule = HeadStop(TopKSampling(k=4), tau=1.0, n=2)
    rule.reset([0])
    g = _gens(1)
    seq = [0.5, 2.0, 0.5, 0.9, 0.3]  # below, above (restart), below, below -> STOP at step 4
    out = [rule(_logits(1), g, distance=torch.tensor([d]), slots=[0])[0] for d in seq[:4]]
    # STOP has by far the largest logit, yet the rule never draws it before the count is reached.
    assert out[:3] != [STOP] * 3 and STOP not in out[:3] and out[3] == STOP
    for _ in range(50):  # masked: never STOP while the distance stays above tau
        rule.reset([0])
        assert rule(_logits(1), g, distance=torch.tensor([3.0]), slots=[0])[0] != STOP


def test_head_rule_counts_per_slot_and_reset_restarts_a_slot():
    rule = HeadStop(TopKSampling(k=2), tau=1.0, n=2)
    rule.reset([0, 1])
    g = _gens(2)
    near, far = torch.tensor([0.2, 0.2]), torch.tensor([0.2, 5.0])
    assert STOP not in rule(_logits(2, False), g, distance=near, slots=[0, 1])
    # Slot 0 reaches n=2; slot 1 was reset by a far reading.
    assert rule(_logits(2, False), g, distance=far, slots=[0, 1])[0] == STOP
    rule.reset([0])  # a new episode in slot 0 starts from 0 again
    assert rule(_logits(1, False), g[:1], distance=torch.tensor([0.2]), slots=[0]) != [STOP]
    # Slots are keys, not row positions: slot 1 alone in row 0 keeps its own count (1 -> 0 -> 1 -> 2).
    assert rule(_logits(1, False), g[:1], distance=torch.tensor([0.2]), slots=[1]) != [STOP]
    assert rule(_logits(1, False), g[:1], distance=torch.tensor([0.2]), slots=[1]) == [STOP]


@pytest.mark.parametrize(
    "head, match",
    [
        ({"tau": 0.0}, "eval.stop_head.tau must be a distance in metres > 0"),
        ({"tau": -1.0}, "eval.stop_head.tau must be a distance in metres > 0"),
        ({"n": 0}, "eval.stop_head.n must be an integer >= 1"),
        ({"n": 1.5}, "eval.stop_head.n must be an integer >= 1"),
        ({"tua": 1.0}, r"unknown eval.stop_head setting\(s\) \['tua'\]"),
    ],
)
def test_head_rule_settings_are_validated(head, match):
    with pytest.raises(IgnavError, match=match):
        action_rule(2, 1.0, "head", head)


@pytest.mark.parametrize("make", [_transformer, _gru])
def test_head_rule_needs_a_policy_with_the_head(make):
    with pytest.raises(IgnavError, match=r"model.distance_weight > 0.*eval.stop=sample"):
        PolicyInference(make(head=False), rule=action_rule(2, 1.0, "head", {"tau": 1.0, "n": 1}))


@pytest.mark.parametrize("make", [_transformer, _gru])
def test_inference_passes_the_heads_last_step_distance_and_resets_the_counts(make, monkeypatch):
    policy = make().eval()
    inf = PolicyInference(policy, rule=action_rule(2, 1.0, "head", {"tau": 1e9, "n": 3}))
    goal, obs, _ = _inputs(B=2, t=3)
    inf.reset([0, 1], goal, [1, 2])
    for t in range(2):
        acts = inf.select_action([0, 1], obs[:, t])
        assert STOP not in acts  # tau is huge: every step counts, but n=3 is not reached yet
    _, log_d = policy.heads(goal, inf.buffer.context([0, 1])[0], inf.buffer.context([0, 1])[1])
    torch.testing.assert_close(inf.last_distance, distance_from_log(log_d[:, -1]))
    inf.reset([1], goal[1:], [3])  # a new episode in slot 1: its count restarts
    acts = inf.select_action([0, 1], obs[:, 2])
    assert acts[0] == STOP and acts[1] != STOP
