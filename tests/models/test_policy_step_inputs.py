"""Per-step extra inputs in both policies, their FIFO at inference, and the GRU's episode state.

The training path (a WindowDataset batch through `forward`) and the rollout path (PolicyInference fed
one step at a time) must compute the same logits for the same episode prefix.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from ignav.data.windows import WindowDataset
from ignav.errors import IgnavError
from ignav.models.gru import BCGRU
from ignav.models.inference import PolicyInference, TopKSampling
from ignav.models.policy import GCBCTransformer
from ignav.task import BOS, NUM_ACTIONS

D, E = 6, 3


def _transformer(T=4, e=E):
    torch.manual_seed(0)
    return GCBCTransformer(
        D,
        d_model=16,
        n_layers=1,
        n_heads=2,
        d_ff=32,
        dropout=0.0,
        context_length=T,
        step_inputs_dim=e,
    ).eval()


def _gru(T=4, e=E):
    torch.manual_seed(0)
    return BCGRU(D, d_model=16, n_layers=2, dropout=0.0, context_length=T, step_inputs_dim=e).eval()


def _window(B=2, t=4, seed=0):
    g = torch.Generator().manual_seed(seed)
    prev = torch.randint(0, NUM_ACTIONS, (B, t), generator=g)
    prev[:, 0] = BOS
    return (
        torch.randn(B, D, generator=g),
        torch.randn(B, t, D, generator=g),
        prev,
        torch.randn(B, t, E, generator=g),
    )


@pytest.mark.parametrize("make", [_transformer, _gru])
def test_step_inputs_reach_the_logits_causally(make):
    policy = make()
    goal, obs, prev, extra = _window()
    logits = policy(goal, obs, prev, extra)
    assert logits.shape == (2, 4, NUM_ACTIONS)
    changed = extra.clone()
    changed[:, 2] += 1.0
    out = policy(goal, obs, prev, changed)
    torch.testing.assert_close(out[:, :2], logits[:, :2])  # earlier steps cannot see step 2
    assert not torch.allclose(out[:, 2], logits[:, 2], rtol=1e-3, atol=1e-7)
    torch.testing.assert_close(policy.act(goal, obs, prev, step_inputs=extra), logits[:, -1])
    with pytest.raises(IgnavError, match="pass step_inputs"):
        policy(goal, obs, prev)
    with pytest.raises(IgnavError, match=r"step_inputs must be \[2, 4, 3\]"):
        policy(goal, obs, prev, extra[..., :2])


@pytest.mark.parametrize("make", [_transformer, _gru])
def test_without_extra_inputs_the_policy_is_unchanged(make):
    plain = make(e=0)
    assert not hasattr(plain, "step_mlp") and plain.step_inputs_dim == 0
    goal, obs, prev, extra = _window()
    assert plain(goal, obs, prev).shape == (2, 4, NUM_ACTIONS)  # forward(goal, obs, prev) as before
    with pytest.raises(IgnavError, match="built without extra inputs"):
        plain(goal, obs, prev, extra)
    # The extra-input MLP adds parameters only when configured; the rest is the same model.
    names = {n for n, _ in make().named_parameters() if not n.startswith("step_mlp.")}
    assert names == {n for n, _ in plain.named_parameters()}


def _episode_dataset(num_steps, seed=0):
    """A WindowDataset over random frames/goals/actions with random per-frame extra inputs."""
    g = torch.Generator().manual_seed(seed)
    num_steps = np.asarray(num_steps)
    N = int(num_steps.sum())
    episodes = {
        "frame_start": np.concatenate([[0], np.cumsum(num_steps)[:-1]]),
        "num_steps": num_steps,
        "path_type": np.zeros(len(num_steps), np.int64),
        "difficulty": np.zeros(len(num_steps), np.int64),
    }
    actions = torch.randint(0, NUM_ACTIONS, (N,), generator=g)
    ds = WindowDataset(
        torch.randn(N, D, generator=g),
        torch.randn(len(num_steps), D, generator=g),
        actions,
        None,
        episodes,
        np.arange(len(num_steps)),
        T=int(num_steps.max()),
        step_inputs=torch.randn(N, E, generator=g),
    )
    return ds


@pytest.mark.parametrize("make", [_transformer, _gru])
def test_rollout_path_equals_training_path_on_an_episode_prefix(make):
    T = 5
    policy = make(T=T)
    ds = _episode_dataset([T, 3])
    batch = ds.__getitems__([(0, 0), (1, 0)])
    assert batch["step_inputs"].shape == (2, T, E)
    assert (batch["step_inputs"][1, 3:] == 0).all()  # padded steps carry zeros
    logits = policy(batch["goal"], batch["obs"], batch["prev_actions"], batch["step_inputs"])
    inf = PolicyInference(policy, rule=TopKSampling(k=1))
    inf.reset([0, 1], batch["goal"], seeds=[0, 1])
    for t in range(T):
        slots = [0, 1] if t < 3 else [0]
        rows = torch.tensor(slots)
        out = inf.next_logits(slots, batch["obs"][rows, t], batch["step_inputs"][rows, t])
        torch.testing.assert_close(out, logits[rows, t], rtol=1e-5, atol=1e-5)
        # The episode took the stored action, which pairs with its next observation.
        frame = ds.frame_start[rows] + t
        inf.record_actions(slots, ds.actions[frame].tolist())
    with pytest.raises(IgnavError, match="needs step_inputs"):
        inf.next_logits([0], batch["obs"][:1, 0])


def test_gru_episode_state_equals_the_gru_over_the_whole_prefix():
    T, steps = 4, 11  # the carried state runs far past the model's T-step window
    policy = _gru(T=T)
    ds = _episode_dataset([steps, 7])
    full = BCGRU(D, d_model=16, n_layers=2, dropout=0.0, context_length=steps, step_inputs_dim=E)
    full.load_state_dict(policy.state_dict())  # the same weights, positions do not matter
    full.eval()
    batch = ds.__getitems__([(0, 0), (1, 0)])
    logits = full(batch["goal"], batch["obs"], batch["prev_actions"], batch["step_inputs"])
    windowed = PolicyInference(policy, rule=TopKSampling(k=1))
    inf = PolicyInference(policy, rule=TopKSampling(k=1), episode_state=True)
    for p in (inf, windowed):
        p.reset([0, 1], batch["goal"], seeds=[0, 1])
    for t in range(steps):
        slots = [0, 1] if t < 7 else [0]
        rows = torch.tensor(slots)
        out = inf.next_logits(slots, batch["obs"][rows, t], batch["step_inputs"][rows, t])
        torch.testing.assert_close(out, logits[rows, t], rtol=1e-5, atol=1e-5)
        if t >= T:  # the T-step window has forgotten the start; the carried state has not
            cut = windowed.next_logits(slots, batch["obs"][rows, t], batch["step_inputs"][rows, t])
            assert not torch.allclose(cut, out, rtol=1e-3, atol=1e-7)
        else:
            windowed.next_logits(slots, batch["obs"][rows, t], batch["step_inputs"][rows, t])
        acts = ds.actions[ds.frame_start[rows] + t].tolist()
        inf.record_actions(slots, acts)
        windowed.record_actions(slots, acts)
    # A new episode in slot 1 starts again from the zero state.
    inf.reset([1], batch["goal"][1:], seeds=[2])
    out = inf.next_logits([1], batch["obs"][1:, 0], batch["step_inputs"][1:, 0])
    torch.testing.assert_close(out, logits[1:, 0], rtol=1e-5, atol=1e-5)


def test_episode_state_needs_a_recurrent_policy():
    with pytest.raises(IgnavError, match="recurrent policy"):
        PolicyInference(_transformer(), episode_state=True)
